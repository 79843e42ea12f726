/* src/http/render.h — the service's documents: job status, submit answer, metrics text and
 * the framing of events as NDJSON or Server-Sent Events.
 *
 * Ownership: functions returning char * hand out a NUL-terminated heap string (length in
 * *len) that the caller frees; NULL means out of memory. Inputs are borrowed.
 *
 * JSON here is assembled around what the codec produced (the result, progress records) and
 * quoted by it (myo_codec_encode_string); no JSON library is used outside src/codec.
 */
#ifndef MYO_HTTP_RENDER_H
#define MYO_HTTP_RENDER_H

#include <stdbool.h>
#include <stddef.h>

#include "jobs/jobs.h"
#include "jobs/pool.h"

/** A growing string; every append is a no-op after an allocation failed (oom). */
struct myo_buf {
    char *p;
    size_t len, cap;
    bool oom;
};
void myo_buf_put(struct myo_buf *b, const char *s, size_t n);
void myo_buf_puts(struct myo_buf *b, const char *s);
void myo_buf_printf(struct myo_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/** Appends s as a JSON string literal (quoted and escaped). */
void myo_buf_quoted(struct myo_buf *b, const char *s, size_t max);
/** The string (NUL-terminated) and its length, or NULL if an allocation failed; the buffer is
 *  reset either way. */
char *myo_buf_take(struct myo_buf *b, size_t *len);
void myo_buf_free(struct myo_buf *b);

/** GET /v1/jobs/{id}. */
char *myo_render_job(const struct myo_job_view *view, size_t *len);
/** GET /v1/jobs: {"jobs": [{"id", "status", "created_at", "started_at", "finished_at"}]}. */
char *myo_render_job_list(const struct myo_job_summary *jobs, long n, size_t *len);
/** The 202 answer of POST /v1/jobs: {"id","status"}. */
char *myo_render_submitted(const char *id, size_t *len);

#define MYO_HTTP_CODES 600
struct myo_http_stats {
    long requests_by_code[MYO_HTTP_CODES];
    long connections_open;
    long connections_total;
    long streams_open;
    long deadline_closed_total; /* connections shut: a request did not arrive in time */
};

struct myo_metrics {
    const struct myo_jobs_stats *jobs;
    const struct myo_pool_stats *pool;
    const struct myo_http_stats *http;
    bool ready, draining;
    double uptime_s;
    const char *version;
};
/** Prometheus text exposition format 0.0.4. */
char *myo_render_metrics(const struct myo_metrics *m, size_t *len);

/** What goes before an event's JSON: "" for NDJSON, "id: N\nevent: T\ndata: " for SSE. Returns
 *  its length (cap must be at least 64). */
size_t myo_render_event_head(char *out, size_t cap, bool sse, uint64_t seq,
                             enum myo_event_type type);
/** What follows it: "\n" or "\n\n". */
const char *myo_render_event_tail(bool sse);
/** A heartbeat: an NDJSON {"type":"heartbeat"} line or an SSE comment. */
const char *myo_render_heartbeat(bool sse);

#endif
