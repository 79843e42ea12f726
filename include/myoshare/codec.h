/* myoshare/codec.h — JSON to problem structs and result structs to JSON.
 *
 * Ownership: input text is borrowed for the call. Functions returning char * hand out a
 * NUL-terminated heap string that the caller releases with free(). No cJSON type crosses this
 * interface: the tree is parsed, copied into plain structs and deleted before returning.
 *
 * Strictness: unknown keys, wrong types, non-finite or out-of-range numbers, empty or duplicate
 * muscle names and limits exceeded are all errors, reported one per field with the RFC 6901
 * pointer of the offending member. Non-finite numbers in a result are MYO_E_NUMERIC, never a
 * silent null.
 */
#ifndef MYOSHARE_CODEC_H
#define MYOSHARE_CODEC_H

#include <stdbool.h>
#include <stddef.h>

#include "myoshare/problem.h"
#include "myoshare/result.h"
#include "myoshare/solve.h"

#ifdef __cplusplus
extern "C" {
#endif

/** JSON values a request may hold: a valid one has about 1000 at most (64 muscles with every
 *  field); a document with more is refused (MYO_E_LIMIT, pointer "") before it is parsed
 *  into a tree, whose memory grows with the number of values. */
#define MYO_CODEC_VALUES_MAX 4096

/** Parses a request (len bytes, need not be NUL-terminated) into problem, applying defaults,
 *  presets and myo_problem_validate(). limits may be NULL for defaults. Returns MYO_OK, or
 *  MYO_E_PARSE / MYO_E_INVALID / MYO_E_LIMIT with every error found in errors. */
enum myo_status myo_codec_decode_request(const char *json, size_t len,
                                         const struct myo_limits *limits,
                                         struct myo_problem *problem,
                                         struct myo_error_list *errors);

/** Why a job named by initial_state {"kind": "after_job", "job": ID} has no final state. */
enum myo_codec_job_lookup {
    MYO_CODEC_JOB_FOUND = 0,
    MYO_CODEC_JOB_UNKNOWN,    /**< no such job of the caller (another caller's job included) */
    MYO_CODEC_JOB_UNFINISHED, /**< queued or running */
    MYO_CODEC_JOB_NO_RESULT,  /**< finished without a result (failed, cancelled before one) */
};

/** The service's lookup of a caller's own job for initial_state.kind "after_job": result()
 *  returns the result JSON of job id (len bytes, heap memory the codec frees), or NULL with
 *  *why saying why not. user is passed back. */
struct myo_codec_jobs {
    char *(*result)(void *user, const char *id, size_t *len, enum myo_codec_job_lookup *why);
    void *user;
};

/** myo_codec_decode_request(), and initial_state {"kind": "after_job", "job": ID} resolved by
 *  jobs into kind "given" with the final state (the last sample of Ma, Mr, Mf of every muscle)
 *  of that job, whose muscles must be the request's (same names, same order). Errors about it
 *  have the pointer /initial_state/job. jobs NULL: "after_job" is MYO_E_UNSUPPORTED (only the
 *  service knows jobs). */
enum myo_status myo_codec_decode_request_jobs(const char *json, size_t len,
                                              const struct myo_limits *limits,
                                              const struct myo_codec_jobs *jobs,
                                              struct myo_problem *problem,
                                              struct myo_error_list *errors);

/** Encodes a problem back to a canonical request (every field explicit). */
char *myo_codec_encode_request(const struct myo_problem *problem, struct myo_error *err);

/** Encodes a result as the `result` object of SPEC §3 (compact JSON). */
char *myo_codec_encode_result(const struct myo_result *result, struct myo_error *err);

/** What myo_codec_export_result() renders. */
enum myo_export_format {
    /** RFC 4180 CSV (CRLF line ends): a header row time_s, then for every muscle M
     *  M.excitation, M.active, M.resting, M.fatigued, M.activation, M.force_n, then
     *  moment_residual_nm; one row per sample. */
    MYO_EXPORT_CSV = 0,
    /** OpenSim storage (.sto), version 1: the header (name, version=1, nRows, nColumns,
     *  inDegrees=no, endheader), the tab-separated labels time, then for every muscle M
     *  M.excitation, M.activation, M.active, M.resting, M.fatigued; one row per sample. */
    MYO_EXPORT_STO,
    /** The stimulation schedules as CSV (RFC 4180, CRLF): a header row time_s, then for every
     *  channel C C.pulse_width_us or C.current_ma; one row per update (result stimulation);
     *  MYO_E_PARSE, pointer /stimulation, for a result without channels. */
    MYO_EXPORT_SCHEDULE,
};

/** Renders a result document (the JSON text of myo_codec_encode_result(), len bytes) as CSV,
 *  .sto or the schedules' CSV; the numbers are written as the JSON has them (their text is
 *  copied: the encoder's shortest round-trip text), so a value reads back equal. Returns the
 *  NUL-terminated text (its length in *out_len when not NULL), or NULL with err set:
 *  MYO_E_PARSE for a text that is not a result (pointer of the offending member), MYO_E_NOMEM.
 *  Memory: 8 bytes a number of the table (where its text is) and the output, never a JSON
 *  tree. */
char *myo_codec_export_result(const char *json, size_t len, enum myo_export_format format,
                              size_t *out_len, struct myo_error *err);

/** The format named "csv", "sto" or "schedule"; false for any other name. */
bool myo_codec_export_format(const char *name, enum myo_export_format *format);

/** Encodes one progress record: {"iteration":..,"pass":..,"objective":..,"inf_pr":..,
 *  "inf_du":..,"elapsed_s":..}. */
char *myo_codec_encode_progress(const struct myo_progress *progress, struct myo_error *err);

/** An RFC 9457 problem document: {"type","title","status","detail","errors":[{pointer,
 *  message}]}. http_status is the status it describes; errors may be NULL. */
char *myo_codec_encode_problem(int http_status, const char *title, const char *detail,
                               const struct myo_error_list *errors);

/** A JSON string literal (with the quotes) of the first max bytes of s (NUL ends it earlier):
 *  escapes what RFC 8259 requires and replaces invalid UTF-8 by U+FFFD, so any C string becomes
 *  valid JSON. For the small documents the service builds around the encoders above (job
 *  status, events, logs). Returns NULL only when out of memory. */
char *myo_codec_encode_string(const char *s, size_t max);

/** The presets as JSON: {"presets":[{"name","description","source","muscles":[...],
 *  "load":{...}}]}. */
char *myo_codec_encode_presets(struct myo_error *err);

#ifdef __cplusplus
}
#endif
#endif
