/* src/http/http.h — the HTTP API of myoshared (the only place with libmicrohttpd).
 *
 * Ownership: the server borrows the job table, the pool and the token set (all must outlive
 * it) and owns its listening socket, connection threads, the deadline watchdog thread, the
 * per-client table, the cached presets document and the page's files (page.h). The configuration
 * (and the TLS PEM texts) is copied.
 */
#ifndef MYO_HTTP_HTTP_H
#define MYO_HTTP_HTTP_H

#include <stdbool.h>
#include <stddef.h>

#include "auth.h"
#include "jobs/jobs.h"
#include "myoshare/problem.h"
#include "myoshare/status.h"
#include "jobs/pool.h"

struct myo_http_config {
    const char *listen;            /* "HOST:PORT", "[V6]:PORT"; port 0 picks a free one */
    unsigned connection_timeout_s; /* an idle or stalled connection is closed after this */
    unsigned max_connections;      /* at once; beyond, new connections are closed at once */
    unsigned max_per_ip;           /* at once from one client address; 0 = no limit */
    size_t max_body_bytes;         /* request bodies above are 413 */
    double job_time_limit_s;       /* a request's solver.time_limit_s is capped to this */
    double heartbeat_s;            /* an idle stream gets a heartbeat this often */
    const char *version;
    /* ---- access control and limits against abuse (issue #4; docs/security.md) ---- */
    struct myo_auth *auth;             /* bearer tokens (borrowed); NULL: none, loopback only */
    bool allow_public;                 /* without auth, a non-loopback address is still allowed */
    const char *tls_cert, *tls_key;    /* PEM text (copied at start), both or neither */
    size_t max_header_bytes;           /* request line + headers at most (431); 0: 32 KiB */
    struct myo_clients_config clients; /* per client: request rate and open streams */
    struct myo_limits limits;          /* per job: muscles, intervals, horizon, time limit */
    /* /metrics: NULL, or the tokens that alone may read it (borrowed); without them and with
     * auth, /metrics is for loopback clients only */
    struct myo_auth *metrics_auth;
    /* ---- the planning page and CORS (issue #20; docs/operations.md, docs/security.md) ---- */
    /* origins (scheme://host[:port]) whose pages may call the API from a browser; NULL-
     * terminated, copied; NULL or empty: no CORS headers at all */
    const char *const *cors_origins;
    const char *asset_dir; /* the page's charting library; NULL: the built-in default */
    /* POST /v1/sweeps (issue #19): variants a sweep may have (413 beyond); 0: the default */
    int max_variants;
};

struct myo_http;

/** Binds and starts serving. */
enum myo_status myo_http_start(const struct myo_http_config *cfg, struct myo_jobs *jobs,
                               struct myo_pool *pool, struct myo_http **out, struct myo_error *err);
/** The bound port (the real one when 0 was asked for). */
int myo_http_port(const struct myo_http *http);
/** Whether the bound address is a loopback one (127.0.0.0/8, ::1). */
bool myo_http_loopback(const struct myo_http *http);
/** From now on /readyz is 503 and submissions are refused with 503. */
void myo_http_set_draining(struct myo_http *http);
/** Event streams open now. */
long myo_http_streams(struct myo_http *http);
/** The directory the page's charting library was read from, and the page's size in bytes. */
const char *myo_http_asset_dir(const struct myo_http *http);
size_t myo_http_page_bytes(const struct myo_http *http);
/** Stops listening, closes every connection (a waiting stream must be woken first with
 *  myo_jobs_stop()), joins the threads and frees. NULL is fine. */
void myo_http_stop(struct myo_http *http);

#endif
