/* myoshare/sweep.h — a sweep: many requests made from one base request, and their summary.
 *
 * Ownership: input text is borrowed for the call. myo_sweep_expand() fills a struct myo_sweep
 * whose strings are heap memory owned by it, released by myo_sweep_deinit() (safe on a zeroed
 * or already deinitialised sweep). Functions returning char * hand out a NUL-terminated heap
 * string that the caller releases with free(). No cJSON type crosses this interface.
 *
 * The sweep document (api/schemas/sweep.schema.json, docs/api.md "Sweeps"):
 *
 *     {"base": REQUEST,
 *      "grid": {POINTER: [VALUE, ...], ...},
 *      "variants": [{POINTER: VALUE, ...}, ...]}
 *
 * POINTER is an RFC 6901 JSON pointer into the base request ("/load/weight_n",
 * "/muscles/0/recruitment/order"; "~1" is a '/' in a key, "~0" a '~'). A variant's request is
 * the base with each of its pointers set to its value: an existing member or array element is
 * replaced; a missing object member is created, and so are missing objects on the way to it
 * ("/discretization/intervals" when the base has no discretization); an array element must
 * exist (index 0..n-1, no "-"). When a pointer goes into /muscles and the base names a preset
 * instead of listing muscles, the variants' requests have the preset written out first: its
 * muscles and load (the base's own load members over the preset's) in place of "preset", which
 * is the same problem, with muscles to set ("/muscles/0/max_excitation").
 *
 * Order: with variants and a grid, every variant is combined with every grid point (the
 * variants' pointers are set first, then the grid's, and a pointer may not be in both); the
 * variants are the outer loop, the grid axes follow in document order with the last axis
 * fastest. Variant k of V variants and a grid of G points is variants[k / G] and grid point
 * k % G. With only a grid, V = 1; with only variants, G = 1.
 *
 * Every variant's request is decoded with the same limits as a single request
 * (myo_codec_decode_request_jobs) before the sweep is accepted: one bad variant rejects it.
 * Error pointers point into the sweep document, at the value that made the variant bad:
 * "/variants/2/~1load~1weight_n" (a value given in variant 2), "/grid/~1load~1weight_n/1"
 * (the second value of that grid axis), followed by the rest of the field's pointer when the
 * value is an object or array ("/variants/0/~1load/weight_n" for {"/load": {"weight_n": -1}});
 * "/base/..." for a field of the base that no variant sets. A pointer that cannot be set (bad
 * syntax, a missing array element, an unknown key) is reported at its key: "/grid/~1load~1x".
 * The message names the variant (its index k, the row it would have) and the request field's
 * own pointer: "variant 2: /load/weight_n: must be in (0, 100000], got -5". A place in the
 * sweep document is reported once, however many variants it spoils (the first of them named).
 */
#ifndef MYOSHARE_SWEEP_H
#define MYOSHARE_SWEEP_H

#include <stdbool.h>
#include <stddef.h>

#include "myoshare/codec.h"
#include "myoshare/problem.h"
#include "myoshare/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Variants a sweep may have unless configured otherwise, and the most it may ever have. */
#define MYO_SWEEP_VARIANTS_DEFAULT 100
#define MYO_SWEEP_VARIANTS_CEILING 1000
/** Bytes of one pointer of a sweep (key of grid or of a variant). */
#define MYO_SWEEP_POINTER_MAX 64
/** Pointers of a grid, and of one entry of variants. */
#define MYO_SWEEP_AXES_MAX 16
/** JSON values a sweep document may hold (its base holds at most MYO_CODEC_VALUES_MAX). */
#define MYO_SWEEP_VALUES_MAX 65536

struct myo_sweep_settings {
    const struct myo_limits *limits;   /**< for every variant's request; NULL: the defaults */
    const struct myo_codec_jobs *jobs; /**< resolves initial_state "after_job"; NULL: none */
    /** most variants; in [1, MYO_SWEEP_VARIANTS_CEILING], default MYO_SWEEP_VARIANTS_DEFAULT.
     *  Beyond it: MYO_E_LIMIT with pointer "/variants" when the variants list alone is too
     *  long, "/grid" otherwise. */
    int max_variants;
};

void myo_sweep_settings_default(struct myo_sweep_settings *settings);

/** One variant of a sweep. */
struct myo_sweep_variant {
    /** the request: the base's JSON with the variant's pointers set, compact, numbers in their
     *  shortest round-trip form (not the canonical form: defaults stay implicit, so what
     *  myo_codec_decode_request() makes of it is exactly what a user sending it alone gets) */
    char *request;
    size_t request_len;
    /** what makes it this variant: a JSON object {POINTER: VALUE, ...}, the entry of variants
     *  first, then the grid axes, in document order ("{}" for an empty entry) */
    char *variant;
    int variants_index; /**< its entry of "variants", -1 without variants */
    int grid_index;     /**< its grid point, last axis fastest; -1 without a grid */
    /** the variant just before it when the two differ only in the grid's last axis and both
     *  values there are numbers (the next value of a numeric axis: a neighbour a solve may
     *  start from, myo_solve_from); -1 otherwise */
    int neighbour;
};

struct myo_sweep {
    int n_variants;
    struct myo_sweep_variant *variants; /**< in the order above */
};

/** Expands and validates a sweep document (len bytes, need not be NUL-terminated). settings
 *  may be NULL for the defaults. Returns MYO_OK with sweep filled, or MYO_E_PARSE /
 *  MYO_E_INVALID / MYO_E_LIMIT / MYO_E_UNSUPPORTED (the code of the first error) with every
 *  error found in errors (the list is overwritten) and sweep zeroed; MYO_E_NOMEM. */
enum myo_status myo_sweep_expand(const char *json, size_t len,
                                 const struct myo_sweep_settings *settings, struct myo_sweep *sweep,
                                 struct myo_error_list *errors);

void myo_sweep_deinit(struct myo_sweep *sweep);

/** One row of a sweep's summary, compact JSON, from the variant's result (result_json, len
 *  bytes, as myo_codec_encode_result() writes it):
 *    {"index", "variant", "status", "message", "iterations",
 *     "indices": {"exponent", "fatigue_s", "activation_s"}, "objective_value", "endurance_s",
 *     "static_endurance_s", "max_moment_residual_nm", "max_relative_moment_error", "passed",
 *     "wall_time_s"}
 *  status and message are the solver's, the residuals and passed the verification's,
 *  wall_time_s the solver's; every number has the very text it has in the result. variant is
 *  the struct myo_sweep_variant's text. Returns NULL with err filled when result_json is not
 *  such a result. */
char *myo_sweep_encode_row(int index, const char *variant, const char *result_json, size_t len,
                           struct myo_error *err);

/** The row of a variant that has no result (its worker died, it was never started): status
 *  status (e.g. "error", "cancelled"), message, the wall time it took, the other fields null.
 *  Returns NULL only when out of memory. */
char *myo_sweep_encode_failed_row(int index, const char *variant, const char *status,
                                  const char *message, double wall_time_s);

/** The summary {"variants": n, "rows": [rows[0], ..., rows[n-1]]}: the rows (from the two
 *  functions above) are copied as they are. Returns NULL only when out of memory. */
char *myo_sweep_encode_summary(int n, char *const *rows);

/** The summary as CSV (RFC 4180, "\r\n" line ends are not used: "\n"): a header line, then one
 *  line per row. Columns: index, job (when the rows have one: the service's), one per
 *  pointer of the variants (in order of first appearance; strings unquoted, other values as
 *  JSON), status, iterations, fatigue_s [s], activation_s [s], objective_value, endurance_s [s],
 * static_endurance_s [s], max_moment_residual_nm [N m], max_relative_moment_error [1], passed,
 * wall_time_s [s], message; null is an empty cell, numbers keep their JSON text. Returns NULL with
 * err filled when summary_json is not a summary. */
char *myo_sweep_summary_csv(const char *summary_json, size_t len, struct myo_error *err);

/* ---- The service's plan (POST /v1/sweeps, src/jobs/sweeps.c) ----
 * myoshared stores a sweep as a job whose request is its plan: {"sweep": [{"variant": TEXT,
 * "time_limit_s": T, "request": TEXT}, ...]}, one entry per variant in the order above, TEXT
 * being a JSON string holding the variant's object and its canonical request (what POST
 * /v1/jobs would store for that request alone, its time limit clamped to the daemon's). */

/** Whether a stored request (len bytes) is a sweep's plan. */
bool myo_sweep_plan_is(const char *text, size_t len);

/** myo_sweep_expand() (settings as there; NULL for the defaults), then each variant's request
 *  decoded and encoded canonical with its time limit at most max_time_limit_s: *plan (heap,
 *  the caller frees), *plan_len and, in *time_limit_s, the longest time limit of a variant.
 *  The codes and errors of myo_sweep_expand(). */
enum myo_status myo_sweep_plan(const char *json, size_t len,
                               const struct myo_sweep_settings *settings, double max_time_limit_s,
                               char **plan, size_t *plan_len, double *time_limit_s,
                               struct myo_error_list *errors);

struct myo_sweep_plan_item {
    char *variant; /**< the variant's object, as myo_sweep_variant's */
    char *request; /**< its canonical request */
    size_t request_len;
    double time_limit_s;
};
struct myo_sweep_plan {
    int n;
    struct myo_sweep_plan_item *items;
};
/** Reads a plan back: MYO_OK with *plan filled (release with myo_sweep_plan_deinit()), or
 *  MYO_E_INVALID / MYO_E_NOMEM with *plan zeroed. */
enum myo_status myo_sweep_plan_decode(const char *text, size_t len, struct myo_sweep_plan *plan);
void myo_sweep_plan_deinit(struct myo_sweep_plan *plan);

/** A row (of myo_sweep_encode_row() or myo_sweep_encode_failed_row()) with "job": job after
 *  its index: the child job whose full result the service keeps. NULL when out of memory or
 *  row is not such a row. */
char *myo_sweep_row_with_job(const char *row, const char *job);

#ifdef __cplusplus
}
#endif
#endif
