/* src/http/http.c — the HTTP API of myoshared on libmicrohttpd (see http.h).
 *
 * DESIGN: the only file that includes microhttpd.h. libmicrohttpd runs one thread per
 * connection (MHD_USE_THREAD_PER_CONNECTION) plus its listening thread, with every limit set
 * explicitly, since it has none by default: a connection timeout (a half-sent request or a
 * client that stops reading is dropped after connection_timeout_s), a total connection limit
 * and a per-address limit. A thread per connection lets an event stream simply block in its
 * content-reader callback on the job's condition variable (jobs.c) with the heartbeat interval
 * as timeout: the client that leaves is noticed at the next write (event or heartbeat), which
 * fails and ends the callback, so a departed client costs one idle thread for at most one
 * heartbeat. (Suspended connections would not notice a client leaving at all.)
 * Each request gets a small context (route, timing, status, body) created on its first
 * callback and freed in the completion callback, which writes the access log line and counts
 * the status for /metrics. Request bodies (POST /v1/jobs, /v1/solve) need to be JSON by their
 * Content-Type (415) and a Content-Length within max_body_bytes, both checked before any byte
 * is read; they are decoded and validated by the codec in the connection's thread, capped to
 * job_time_limit_s, re-encoded canonically and handed to the job table; numerics happen only
 * in the workers. Every 4xx and 5xx body is an RFC 9457 problem document from
 * myo_codec_encode_problem(). The counters are atomics.
 *
 * Access control and limits against abuse (issue #4, docs/security.md) are decided on the
 * headers, in authorize(), before anything else: with tokens (auth.c) a request without a
 * known bearer token is 401 whatever its route (but /livez); then the client's token bucket
 * (keyed by its token's digest, or its address without tokens) may make it 429. A job is
 * found only by its owner (find_own_job(): another owner's job is 404). Event streams take a
 * per-client slot, given back when the stream is freed. GET /v1/jobs lists the caller's own
 * jobs from the store (myo_jobs_list_owned). The per-job limits are the decoder's
 * (myo_limits). libmicrohttpd's timeout being one of inactivity, a watchdog thread gives
 * every request a deadline to arrive whole (struct conn). TLS is libmicrohttpd's (GnuTLS),
 * with the PEM texts read by main.c.
 *
 * The planning page (issue #20, page.h) is served at / from memory, to anyone (it holds no
 * data; the API calls it makes carry the token), with a strict Content-Security-Policy. CORS
 * for the front-ends of other origins (--cors-origin): begin() compares the Origin header
 * with the allowed list; a preflight (OPTIONS with Access-Control-Request-Method) from an
 * allowed origin is answered 204 before authorize(), since browsers send it without
 * credentials, and every answer to an allowed origin carries Access-Control-Allow-Origin
 * (queue()). An origin not listed gets no CORS header, which makes its browser refuse.
 */
#include "http.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>

#include "log/log.h"
#include "myoshare/codec.h"
#include "myoshare/sweep.h"
#include "page.h"
#include "render.h"

#define STREAM_BLOCK ((size_t)64 << 10)
#define THREAD_STACK ((size_t)1 << 20)

#define CT_JSON "application/json"
#define CT_PROBLEM "application/problem+json"
#define CT_NDJSON "application/x-ndjson"
#define CT_SSE "text/event-stream"
#define CT_METRICS "text/plain; version=0.0.4; charset=utf-8"

struct myo_http {
    struct MHD_Daemon *daemon;
    struct myo_http_config cfg;
    char listen[256];
    char version[32];
    struct myo_jobs *jobs;
    struct myo_pool *pool;
    char *presets;
    size_t presets_len;
    int port;
    double started;
    atomic_bool draining;
    atomic_long by_code[MYO_HTTP_CODES];
    atomic_long connections_open, connections_total, streams_open;
    struct myo_clients *clients; /* access control: per-client rate and streams */
    char *tls_cert, *tls_key;
    bool loopback;
    /* the request deadline (slow clients): every open connection, and its watchdog */
    pthread_mutex_t conns_lock;
    pthread_cond_t conns_cond;
    struct conn *conns;
    pthread_t watchdog;
    bool watchdog_on, watchdog_stop;
    atomic_long deadline_cuts;
    /* decoding memory (issue #18): request bodies held at once, in bytes, and decodes under
     * way, each bounded (docs/security.md, Limits) */
    atomic_size_t body_bytes;
    size_t body_budget;
    pthread_mutex_t decode_lock;
    pthread_cond_t decode_cond;
    int decoding;
    /* the planning page and CORS (issue #20) */
    struct myo_page *page;
    char **cors; /* the allowed origins, copied; NULL-terminated */
};

#define DECODES_AT_ONCE 4
#define BODY_BUDGET_MIN ((size_t)64 << 20)

/* An open connection. libmicrohttpd's timeout is one of inactivity: a client that sends a
 * header byte every few seconds would hold its connection (and thread) for ever. So every
 * request must arrive whole (line, headers, body) within connection_timeout_s of the
 * connection's opening or of the previous response; the watchdog shuts down the socket of
 * one that does not. The entry leaves the list (under conns_lock) in the close notification,
 * which libmicrohttpd makes before it closes the socket: a listed fd is always this
 * connection's. */
struct conn {
    int fd;
    _Atomic double deadline; /* monotonic; 0 while a response is under way */
    char remote[64];
    struct conn *prev, *next;
};

enum route {
    ROUTE_NONE = 0,
    ROUTE_LIVEZ,
    ROUTE_READYZ,
    ROUTE_METRICS,
    ROUTE_PRESETS,
    ROUTE_JOBS,
    ROUTE_JOB,
    ROUTE_EVENTS,
    ROUTE_SOLVE,
    ROUTE_RESULT, /* /v1/jobs/{id}/result */
    ROUTE_PAGE,   /* a file of the planning page (page.h) */
    ROUTE_SWEEPS, /* POST /v1/sweeps (issue #19): a sweep is a job, read at /v1/jobs/{id} */
};

struct req {
    enum route route;
    char id[MYO_JOB_ID_LEN + 1]; /* the job of the path, or the one created */
    char method[12];
    char path[160];
    char remote[64];
    double start;
    int status;
    bool responded;
    char *body;
    size_t body_len, body_cap;
    size_t body_reserved; /* bytes of the server's body budget this request holds */
    /* access control (issue #4) */
    char owner[MYO_OWNER_LEN + 1];  /* hex SHA-256 of the bearer token; "" without auth */
    char client[MYO_OWNER_LEN + 8]; /* rate and stream key: the owner, or the address */
    int deny;                       /* 0, or 401 / 429: the answer, decided on the headers */
    bool bad_token;                 /* 401: a token was given but is not known */
    int retry_after;                /* 429 */
    bool stream_slot;               /* holds one of the client's stream slots */
    bool loopback;                  /* the client's address is a loopback one */
    bool close;                     /* answer with Connection: close (a framing refusal) */
    /* the planning page and CORS (issue #20) */
    const struct myo_page_file *file; /* ROUTE_PAGE: the file */
    bool preflight;                   /* a CORS preflight from an allowed origin: 204 */
    bool cors_vary;                   /* CORS is configured: every answer varies by Origin */
    char cors_origin[256];            /* the request's Origin, when it is an allowed one */
};

struct stream {
    struct myo_http *h;
    struct myo_job *job;
    char client[MYO_OWNER_LEN + 8]; /* whose stream slot it holds */
    bool sse;
    bool solve; /* POST /v1/solve: a client leaving before the end cancels the job */
    bool final_sent, done;
    uint64_t cursor;
    double heartbeat_s;
    char head[96];
    size_t head_len, head_off;
    struct myo_blob *body;
    size_t body_off;
    const char *tail;
    size_t tail_len, tail_off;
};

/* ---- small helpers ---- */

static bool is_loopback(const struct sockaddr_storage *ss);

static bool streq_ci(const char *a, const char *b)
{
    for (; *a != '\0' && *b != '\0'; a++, b++)
        if (tolower((unsigned char)*a) != tolower((unsigned char)*b))
            return false;
    return *a == *b;
}

/* Parses a decimal unsigned integer, all of s; false on anything else or overflow. */
static bool parse_u64(const char *s, uint64_t *out)
{
    if (s == NULL || *s == '\0')
        return false;
    uint64_t v = 0;
    for (const char *p = s; *p != '\0'; p++) {
        if (*p < '0' || *p > '9')
            return false;
        unsigned d = (unsigned)(*p - '0');
        if (v > (UINT64_MAX - d) / 10)
            return false;
        v = v * 10 + d;
    }
    *out = v;
    return true;
}

/* A request header's value without the optional whitespace (SP, HTAB) around it (RFC 9110
 * §5.5: it is not part of the value), copied into buf (cap bytes); NULL when the header is
 * absent. A longer value is cut to cap - 1 bytes and *cut set, so that a caller that bounds
 * the value (Idempotency-Key) can refuse it. */
static const char *header_trimmed(struct MHD_Connection *c, const char *name, char *buf, size_t cap,
                                  bool *cut)
{
    const char *v = MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
    if (cut != NULL)
        *cut = false;
    if (v == NULL)
        return NULL;
    while (*v == ' ' || *v == '\t')
        v++;
    size_t n = strlen(v);
    while (n > 0 && (v[n - 1] == ' ' || v[n - 1] == '\t'))
        n--;
    if (n >= cap) {
        n = cap - 1;
        if (cut != NULL)
            *cut = true;
    }
    memcpy(buf, v, n);
    buf[n] = '\0';
    return buf;
}

/* Whether an Accept header asks for text/event-stream (and not with q=0). */
static bool wants_sse(const char *accept)
{
    if (accept == NULL)
        return false;
    const char *p = accept;
    while (*p != '\0') {
        while (*p == ' ' || *p == ',')
            p++;
        const char *end = strchr(p, ',');
        size_t n = end != NULL ? (size_t)(end - p) : strlen(p);
        char item[128];
        snprintf(item, sizeof item, "%.*s", (int)(n < sizeof item ? n : sizeof item - 1), p);
        char *semi = strchr(item, ';');
        char *params = semi != NULL ? semi + 1 : NULL;
        if (semi != NULL)
            *semi = '\0';
        size_t k = strlen(item);
        while (k > 0 && item[k - 1] == ' ')
            item[--k] = '\0';
        if (streq_ci(item, CT_SSE)) {
            bool zero = false;
            for (char *q = params; q != NULL && *q != '\0'; q++) {
                if ((q[0] == 'q' || q[0] == 'Q') && q[1] == '=') {
                    zero = strtod(q + 2, NULL) <= 0.0;
                    break;
                }
            }
            return !zero;
        }
        p += n;
    }
    return false;
}

static enum route parse_route(const char *url, char id[MYO_JOB_ID_LEN + 1])
{
    id[0] = '\0';
    if (strcmp(url, "/livez") == 0)
        return ROUTE_LIVEZ;
    if (strcmp(url, "/readyz") == 0)
        return ROUTE_READYZ;
    if (strcmp(url, "/metrics") == 0)
        return ROUTE_METRICS;
    if (strcmp(url, "/v1/presets") == 0)
        return ROUTE_PRESETS;
    if (strcmp(url, "/v1/jobs") == 0)
        return ROUTE_JOBS;
    if (strcmp(url, "/v1/solve") == 0)
        return ROUTE_SOLVE;
    if (strcmp(url, "/v1/sweeps") == 0)
        return ROUTE_SWEEPS;
    const char *prefix = "/v1/jobs/";
    size_t pl = strlen(prefix);
    if (strncmp(url, prefix, pl) != 0)
        return ROUTE_NONE;
    const char *rest = url + pl;
    const char *slash = strchr(rest, '/');
    size_t n = slash != NULL ? (size_t)(slash - rest) : strlen(rest);
    if (n != MYO_JOB_ID_LEN)
        return ROUTE_NONE;
    memcpy(id, rest, n);
    id[n] = '\0';
    if (!myo_job_id_valid(id)) {
        id[0] = '\0';
        return ROUTE_NONE;
    }
    if (slash == NULL)
        return ROUTE_JOB;
    if (strcmp(slash, "/events") == 0)
        return ROUTE_EVENTS;
    if (strcmp(slash, "/result") == 0)
        return ROUTE_RESULT;
    id[0] = '\0';
    return ROUTE_NONE;
}

static const char *allowed_methods(enum route r)
{
    switch (r) {
    case ROUTE_JOBS:
        return "GET, HEAD, POST";
    case ROUTE_SOLVE:
    case ROUTE_SWEEPS:
        return "POST";
    case ROUTE_JOB:
        return "GET, HEAD, DELETE";
    default:
        return "GET, HEAD";
    }
}

static bool method_allowed(enum route r, const char *m)
{
    bool get = strcmp(m, "GET") == 0 || strcmp(m, "HEAD") == 0;
    switch (r) {
    case ROUTE_JOBS:
        return get || strcmp(m, "POST") == 0;
    case ROUTE_SOLVE:
    case ROUTE_SWEEPS:
        return strcmp(m, "POST") == 0;
    case ROUTE_JOB:
        return get || strcmp(m, "DELETE") == 0;
    default:
        return get;
    }
}

/* ---- the request deadline (slow clients; see struct conn) ---- */

static void deadline_set(struct MHD_Connection *c, double deadline)
{
    const union MHD_ConnectionInfo *si =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    if (si != NULL && si->socket_context != NULL)
        atomic_store(&((struct conn *)si->socket_context)->deadline, deadline);
}

/* Every 100 ms: shuts down the socket of every connection past its deadline. libmicrohttpd's
 * thread then reads the end of the stream and closes the connection itself. */
static void *watchdog_main(void *arg)
{
    struct myo_http *h = arg;
    pthread_mutex_lock(&h->conns_lock);
    while (!h->watchdog_stop) {
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        ts.tv_nsec += 100 * 1000 * 1000;
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&h->conns_cond, &h->conns_lock, &ts);
        double now = myo_log_mono_s();
        for (struct conn *k = h->conns; k != NULL; k = k->next) {
            double d = atomic_load(&k->deadline);
            if (d > 0 && now > d) {
                atomic_store(&k->deadline, 0.0);
                shutdown(k->fd, SHUT_RDWR);
                atomic_fetch_add(&h->deadline_cuts, 1);
                struct myo_log_line l;
                myo_log_begin(&l, MYO_LOG_INFO,
                              "connection closed: the request did not arrive in time");
                myo_log_str(&l, "remote", k->remote);
                myo_log_int(&l, "timeout_s", h->cfg.connection_timeout_s);
                myo_log_end(&l);
            }
        }
    }
    pthread_mutex_unlock(&h->conns_lock);
    return NULL;
}

/* ---- responses ---- */

static enum MHD_Result queue(struct MHD_Connection *c, struct req *r, int status,
                             struct MHD_Response *resp)
{
    if (resp == NULL)
        return MHD_NO;
    if (MHD_get_response_header(resp, "Cache-Control") == NULL)
        MHD_add_response_header(resp, "Cache-Control", "no-store");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    /* CORS (issue #20): an allowed origin may read the answer and the two headers a client
     * acts on; any other origin gets no CORS header at all, so its browser hides the answer */
    if (r->cors_vary)
        MHD_add_response_header(resp, "Vary", "Origin");
    if (r->cors_origin[0] != '\0') {
        MHD_add_response_header(resp, "Access-Control-Allow-Origin", r->cors_origin);
        MHD_add_response_header(resp, "Access-Control-Expose-Headers", "Location, Retry-After");
    }
    if (r->close)
        MHD_add_response_header(resp, "Connection", "close");
    deadline_set(c, 0); /* the request is in: no deadline while it is answered */
    enum MHD_Result rc = MHD_queue_response(c, (unsigned)status, resp);
    MHD_destroy_response(resp);
    r->status = status;
    r->responded = true;
    return rc;
}

/* A heap body (taken: freed by libmicrohttpd). */
static struct MHD_Response *heap_response(char *body, size_t len, const char *type)
{
    if (body == NULL)
        return NULL;
    struct MHD_Response *resp = MHD_create_response_from_buffer(len, body, MHD_RESPMEM_MUST_FREE);
    if (resp == NULL) {
        free(body);
        return NULL;
    }
    MHD_add_response_header(resp, "Content-Type", type);
    return resp;
}

static const char *reason_phrase(int status)
{
    switch (status) {
    case 400:
        return "Bad Request";
    case 401:
        return "Unauthorized";
    case 403:
        return "Forbidden";
    case 429:
        return "Too Many Requests";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 406:
        return "Not Acceptable";
    case 409:
        return "Conflict";
    case 411:
        return "Length Required";
    case 413:
        return "Content Too Large";
    case 415:
        return "Unsupported Media Type";
    case 422:
        return "Unprocessable Content";
    case 431:
        return "Request Header Fields Too Large";
    case 503:
        return "Service Unavailable";
    default:
        return "Internal Server Error";
    }
}

/* A problem document; retry_after > 0 adds Retry-After, allow adds Allow. */
static enum MHD_Result problem(struct MHD_Connection *c, struct req *r, int status,
                               const char *detail, const struct myo_error_list *errors,
                               int retry_after, const char *allow)
{
    char *doc = myo_codec_encode_problem(status, reason_phrase(status), detail, errors);
    struct MHD_Response *resp = heap_response(doc, doc != NULL ? strlen(doc) : 0, CT_PROBLEM);
    if (resp == NULL)
        return MHD_NO;
    if (retry_after > 0) {
        char v[16];
        snprintf(v, sizeof v, "%d", retry_after);
        MHD_add_response_header(resp, "Retry-After", v);
    }
    if (allow != NULL)
        MHD_add_response_header(resp, "Allow", allow);
    return queue(c, r, status, resp);
}

/* One error with a pointer, as a list. */
static enum MHD_Result problem1(struct MHD_Connection *c, struct req *r, int status,
                                enum myo_status code, const char *pointer, const char *detail,
                                const char *message)
{
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    myo_error_list_add(&errors, code, pointer, "%s", message);
    return problem(c, r, status, detail, &errors, 0, NULL);
}

/* A JSON body (taken over: freed by libmicrohttpd), with a Location header unless NULL. */
static enum MHD_Result json_at(struct MHD_Connection *c, struct req *r, int status, char *body,
                               size_t len, const char *location)
{
    struct MHD_Response *resp = heap_response(body, len, CT_JSON);
    if (resp == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    if (location != NULL)
        MHD_add_response_header(resp, "Location", location);
    return queue(c, r, status, resp);
}

static enum MHD_Result json(struct MHD_Connection *c, struct req *r, int status, char *body,
                            size_t len)
{
    return json_at(c, r, status, body, len, NULL);
}

static enum MHD_Result static_json(struct MHD_Connection *c, struct req *r, int status,
                                   const char *body)
{
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(strlen(body), (void *)body, MHD_RESPMEM_PERSISTENT);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "Content-Type", CT_JSON);
    return queue(c, r, status, resp);
}

/* ---- event streams ---- */

/* Copies pending bytes of the current event (head, body, tail) into buf. */
static size_t stream_drain(struct stream *s, char *buf, size_t max)
{
    size_t n = 0;
    if (s->head_off < s->head_len && n < max) {
        size_t k = s->head_len - s->head_off;
        if (k > max - n)
            k = max - n;
        memcpy(buf + n, s->head + s->head_off, k);
        s->head_off += k;
        n += k;
    }
    if (s->body != NULL && s->head_off == s->head_len && n < max) {
        size_t k = s->body->len - s->body_off;
        if (k > max - n)
            k = max - n;
        memcpy(buf + n, s->body->text + s->body_off, k);
        s->body_off += k;
        n += k;
        if (s->body_off == s->body->len) {
            myo_blob_unref(s->body);
            s->body = NULL;
        }
    }
    if (s->body == NULL && s->head_off == s->head_len && s->tail_off < s->tail_len && n < max) {
        size_t k = s->tail_len - s->tail_off;
        if (k > max - n)
            k = max - n;
        memcpy(buf + n, s->tail + s->tail_off, k);
        s->tail_off += k;
        n += k;
    }
    return n;
}

static bool stream_pending(const struct stream *s)
{
    return s->head_off < s->head_len || s->body != NULL || s->tail_off < s->tail_len;
}

static ssize_t stream_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    struct stream *s = cls;
    size_t n = 0;
    for (;;) {
        n += stream_drain(s, buf + n, max - n);
        if (stream_pending(s))
            return (ssize_t)n; /* buf is full */
        if (s->done)
            return n > 0 ? (ssize_t)n : MHD_CONTENT_READER_END_OF_STREAM;
        struct myo_event ev;
        /* with bytes in hand, only take what is already there */
        int rc =
            myo_jobs_next_event(s->h->jobs, s->job, s->cursor, n > 0 ? 0 : s->heartbeat_s, &ev);
        if (rc == 1) {
            s->cursor = ev.seq;
            s->head_len = myo_render_event_head(s->head, sizeof s->head, s->sse, ev.seq, ev.type);
            s->head_off = 0;
            s->body = ev.json;
            s->body_off = 0;
            s->tail = myo_render_event_tail(s->sse);
            s->tail_len = strlen(s->tail);
            s->tail_off = 0;
            if (ev.final) {
                s->final_sent = true;
                s->done = true;
            }
        } else if (rc == 0) {
            if (n > 0)
                return (ssize_t)n;
            s->head_len = s->head_off = 0;
            s->tail = myo_render_heartbeat(s->sse);
            s->tail_len = strlen(s->tail);
            s->tail_off = 0;
        } else {
            s->done = true;
        }
    }
}

static void stream_free(void *cls)
{
    struct stream *s = cls;
    if (s->solve && !s->final_sent) {
        enum myo_cancel c = myo_jobs_cancel(s->h->jobs, s->job);
        if (c == MYO_CANCEL_DONE || c == MYO_CANCEL_REQUESTED) {
            struct myo_log_line l;
            myo_log_begin(&l, MYO_LOG_INFO, "client left a solve stream: job cancelled");
            myo_log_str(&l, "job", myo_job_id(s->job));
            myo_log_end(&l);
        }
    }
    myo_blob_unref(s->body);
    myo_jobs_unref(s->h->jobs, s->job);
    myo_clients_stream_close(s->h->clients, s->client);
    atomic_fetch_sub(&s->h->streams_open, 1);
    free(s);
}

/* Starts streaming job's events after `after` (takes the job reference and the client's
 * stream slot, r->stream_slot, which the caller must hold). */
static enum MHD_Result start_stream(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                                    struct myo_job *job, bool sse, bool solve, uint64_t after,
                                    int status, const char *location)
{
    struct stream *s = calloc(1, sizeof *s);
    if (s == NULL) {
        myo_jobs_unref(h->jobs, job);
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    }
    snprintf(s->client, sizeof s->client, "%s", r->client);
    r->stream_slot = false; /* the stream's now: released by stream_free */
    s->h = h;
    s->job = job;
    s->sse = sse;
    s->solve = solve;
    s->cursor = after;
    s->heartbeat_s = h->cfg.heartbeat_s;
    atomic_fetch_add(&h->streams_open, 1);
    struct MHD_Response *resp = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, STREAM_BLOCK,
                                                                  stream_read, s, stream_free);
    if (resp == NULL) {
        stream_free(s);
        return MHD_NO;
    }
    MHD_add_response_header(resp, "Content-Type", sse ? CT_SSE : CT_NDJSON);
    MHD_add_response_header(resp, "X-Accel-Buffering", "no"); /* nginx: do not buffer */
    if (location != NULL)
        MHD_add_response_header(resp, "Location", location);
    return queue(c, r, status, resp);
}

/* ---- access control (issue #4) ---- */

/* 401 with the challenge of RFC 6750; error="invalid_token" when a token was given. */
static enum MHD_Result unauthorized(struct MHD_Connection *c, struct req *r)
{
    const char *detail = r->bad_token ? "the bearer token is not valid"
                                      : "this endpoint needs an Authorization: Bearer token";
    char *doc = myo_codec_encode_problem(401, reason_phrase(401), detail, NULL);
    struct MHD_Response *resp = heap_response(doc, doc != NULL ? strlen(doc) : 0, CT_PROBLEM);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "WWW-Authenticate",
                            r->bad_token ? "Bearer realm=\"myoshare\", error=\"invalid_token\""
                                         : "Bearer realm=\"myoshare\"");
    return queue(c, r, 401, resp);
}

/* Decides, on the headers, whether the request may go on: r->deny is 0, 401 or 429. Sets the
 * owner and the client key. /livez is open to all and counts against nothing. */
static void authorize(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    r->owner[0] = '\0';
    snprintf(r->client, sizeof r->client, "ip:%s", r->remote);
    if (r->route == ROUTE_LIVEZ || r->route == ROUTE_PAGE)
        return; /* the page holds no data: it is what a person types the token into */
    if (h->cfg.auth != NULL || h->cfg.metrics_auth != NULL) {
        /* the value without the whitespace around it; a longer one is no token of ours */
        char buf[1024];
        bool cut = false;
        const char *a = header_trimmed(c, "Authorization", buf, sizeof buf, &cut);
        bool bearer = a != NULL && strncasecmp(a, "Bearer ", 7) == 0;
        const char *tok = bearer ? a + 7 : "";
        while (*tok == ' ')
            tok++;
        size_t n = cut ? 0 : strlen(tok);
        /* /metrics shows every client's activity: with --metrics-token only that token reads
         * it (a client's token is 403), else with --auth-tokens only a client on a loopback
         * address (docs/security.md) */
        char metrics_owner[MYO_OWNER_LEN + 1];
        if (r->route == ROUTE_METRICS && h->cfg.metrics_auth != NULL && n > 0 &&
            myo_auth_check(h->cfg.metrics_auth, tok, n, metrics_owner)) {
            snprintf(r->client, sizeof r->client, "%s", metrics_owner);
            goto rate;
        }
        if (h->cfg.auth != NULL) {
            if (!bearer || n == 0 || !myo_auth_check(h->cfg.auth, tok, n, r->owner)) {
                r->owner[0] = '\0';
                r->deny = 401;
                r->bad_token = bearer && (n > 0 || cut);
                return;
            }
            snprintf(r->client, sizeof r->client, "%s", r->owner);
        } else if (r->route == ROUTE_METRICS) {
            r->deny = 401; /* a metrics token is configured and this is not it */
            r->bad_token = bearer && (n > 0 || cut);
            return;
        }
        if (r->route == ROUTE_METRICS && (h->cfg.metrics_auth != NULL || !r->loopback)) {
            r->deny = 403;
            return;
        }
    }
rate:
    if (!myo_clients_take(h->clients, r->client, myo_log_mono_s(), &r->retry_after))
        r->deny = 429;
}

/* The answer to a denied request (r->deny != 0). */
static enum MHD_Result deny(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    if (r->deny == 401)
        return unauthorized(c, r);
    if (r->deny == 403)
        return problem(c, r, 403,
                       h->cfg.metrics_auth != NULL
                           ? "the metrics need the metrics token (--metrics-token), not a "
                             "client's"
                           : "the metrics are served to loopback clients only (or give the "
                             "daemon --metrics-token)",
                       NULL, 0, NULL);
    char detail[160];
    snprintf(detail, sizeof detail,
             "too many requests: this server allows %g a second from one client (burst %g); "
             "retry later",
             h->cfg.clients.rate, h->cfg.clients.burst);
    return problem(c, r, 429, detail, NULL, r->retry_after, NULL);
}

/* Takes one of the client's stream slots; false (with the 429 queued) when it has none. */
static bool take_stream_slot(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                             enum MHD_Result *rc)
{
    if (myo_clients_stream_open(h->clients, r->client)) {
        r->stream_slot = true;
        return true;
    }
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    myo_error_list_add(&errors, MYO_E_LIMIT, "",
                       "this client has %d event streams open already, the most allowed",
                       h->cfg.clients.max_streams);
    *rc = problem(c, r, 429, "too many open event streams: close one first", &errors, 1, NULL);
    return false;
}

/* The job of the path if it exists and is the client's own; another client's job is not
 * found, exactly like a job that does not exist (404, not 403: ids cannot be probed), and by
 * the same path: the job table asks the store for both (myo_jobs_find_owned). */
static struct myo_job *find_own_job(struct myo_http *h, struct req *r)
{
    return myo_jobs_find_owned(h->jobs, r->id, r->owner);
}

/* ---- handlers ---- */

static enum MHD_Result on_readyz(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    if (atomic_load(&h->draining))
        return problem(c, r, 503, "draining: the daemon is shutting down", NULL, 0, NULL);
    struct myo_pool_stats ps;
    myo_pool_stats(h->pool, &ps);
    if (ps.ready == 0)
        return problem(c, r, 503, "starting: no worker is ready yet", NULL, 1, NULL);
    struct myo_buf b = {0};
    myo_buf_printf(&b, "{\"status\":\"ready\",\"workers_ready\":%d,\"workers\":%d}", ps.ready,
                   ps.configured);
    size_t len = 0;
    char *body = myo_buf_take(&b, &len);
    return json(c, r, 200, body, len);
}

static enum MHD_Result on_metrics(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    struct myo_jobs_stats js;
    struct myo_pool_stats ps;
    struct myo_http_stats *hs = calloc(1, sizeof *hs); /* 5 kB: off the thread's stack */
    if (hs == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    myo_jobs_stats(h->jobs, &js);
    myo_pool_stats(h->pool, &ps);
    for (int i = 0; i < MYO_HTTP_CODES; i++)
        hs->requests_by_code[i] = atomic_load(&h->by_code[i]);
    hs->connections_open = atomic_load(&h->connections_open);
    hs->connections_total = atomic_load(&h->connections_total);
    hs->streams_open = atomic_load(&h->streams_open);
    hs->deadline_closed_total = atomic_load(&h->deadline_cuts);
    struct myo_metrics m = {&js,
                            &ps,
                            hs,
                            !atomic_load(&h->draining) && ps.ready > 0,
                            atomic_load(&h->draining),
                            myo_log_mono_s() - h->started,
                            h->version};
    size_t len = 0;
    char *text = myo_render_metrics(&m, &len);
    free(hs);
    struct MHD_Response *resp = heap_response(text, len, CT_METRICS);
    if (resp == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    return queue(c, r, 200, resp);
}

static enum MHD_Result on_presets(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(h->presets_len, h->presets, MHD_RESPMEM_PERSISTENT);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "Content-Type", CT_JSON);
    return queue(c, r, 200, resp);
}

static enum MHD_Result not_found_job(struct MHD_Connection *c, struct req *r)
{
    return problem(c, r, 404, "no job with this id (it never existed or was forgotten)", NULL, 0,
                   NULL);
}

static enum MHD_Result on_job(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                              const char *method)
{
    struct myo_job *job = find_own_job(h, r);
    if (job == NULL)
        return not_found_job(c, r);
    int status = 200;
    if (strcmp(method, "DELETE") == 0) {
        enum myo_cancel cr = myo_jobs_cancel(h->jobs, job);
        if (cr == MYO_CANCEL_FINISHED) {
            struct myo_job_view v;
            myo_jobs_view(h->jobs, job, &v);
            char detail[96];
            snprintf(detail, sizeof detail, "the job has already %s", myo_job_status_str(v.status));
            myo_job_view_deinit(&v);
            myo_jobs_unref(h->jobs, job);
            return problem(c, r, 409, detail, NULL, 0, NULL);
        }
        status = cr == MYO_CANCEL_REQUESTED ? 202 : 200;
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "cancel requested");
        myo_log_str(&l, "job", r->id);
        myo_log_end(&l);
    }
    struct myo_job_view v;
    myo_jobs_view(h->jobs, job, &v);
    myo_jobs_unref(h->jobs, job);
    size_t len = 0;
    char *body = myo_render_job(&v, &len);
    myo_job_view_deinit(&v);
    return json(c, r, status, body, len);
}

#define LIST_DEFAULT 50
#define LIST_MAX 200

/* GET /v1/jobs (issue #20): the caller's own jobs, newest first, ?limit=N of them. */
static enum MHD_Result on_list(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    uint64_t limit = LIST_DEFAULT;
    const char *ql = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "limit");
    if (ql != NULL && (!parse_u64(ql, &limit) || limit < 1 || limit > LIST_MAX))
        return problem1(c, r, 400, MYO_E_INVALID, "", "the query parameter 'limit' is invalid",
                        "limit must be an integer from 1 to 200");
    struct myo_job_summary *list = calloc(limit, sizeof *list);
    if (list == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    long n = myo_jobs_list_owned(h->jobs, r->owner, list, (long)limit);
    if (n < 0) {
        free(list);
        return problem(c, r, 500, "the job store cannot be read (see the daemon's log)", NULL, 0,
                       NULL);
    }
    size_t len = 0;
    char *body = myo_render_job_list(list, n, &len);
    free(list);
    return json(c, r, 200, body, len);
}

static enum MHD_Result on_events(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                                 const char *method)
{
    uint64_t after = 0;
    const char *qa = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "after");
    char le_buf[32];
    bool le_cut = false;
    const char *le = header_trimmed(c, "Last-Event-ID", le_buf, sizeof le_buf, &le_cut);
    if (qa != NULL && !parse_u64(qa, &after))
        return problem1(c, r, 400, MYO_E_INVALID, "", "the query parameter 'after' is invalid",
                        "after must be a non-negative integer (a sequence number)");
    if (qa == NULL && le != NULL && (le_cut || !parse_u64(le, &after)))
        return problem1(c, r, 400, MYO_E_INVALID, "", "the Last-Event-ID header is invalid",
                        "Last-Event-ID must be a non-negative integer (a sequence number)");
    struct myo_job *job = find_own_job(h, r);
    if (job == NULL)
        return not_found_job(c, r);
    bool sse = wants_sse(MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Accept"));
    struct myo_job_view v;
    myo_jobs_view(h->jobs, job, &v);
    bool final = v.status >= MYO_JOB_SUCCEEDED;
    uint64_t last = v.last_seq;
    myo_job_view_deinit(&v);
    if (strcmp(method, "HEAD") == 0 || (sse && final && after >= last)) {
        /* HEAD: headers only. SSE past the end of a finished job: 204 tells an EventSource
         * to stop reconnecting. */
        myo_jobs_unref(h->jobs, job);
        struct MHD_Response *resp =
            MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
        if (resp == NULL)
            return MHD_NO;
        int status = strcmp(method, "HEAD") == 0 ? 200 : 204;
        if (status == 200)
            MHD_add_response_header(resp, "Content-Type", sse ? CT_SSE : CT_NDJSON);
        return queue(c, r, status, resp);
    }
    enum MHD_Result rc;
    if (!take_stream_slot(c, r, h, &rc)) {
        myo_jobs_unref(h->jobs, job);
        return rc;
    }
    return start_stream(c, r, h, job, sse, false, after, 200, NULL);
}

/* ---- GET /v1/jobs/{id}/result: the result document, or it as CSV or OpenSim .sto ---- */

/* The representations of a result, in the order of preference of equal q values. */
static const struct {
    const char *type; /* the media type an Accept range is matched against */
    const char *content_type;
    const char *name; /* ?format= and the file name's extension */
} result_formats[] = {
    {CT_JSON, CT_JSON, "json"},
    {"text/csv", "text/csv; charset=utf-8; header=present", "csv"},
    {"application/vnd.opensim.sto", "application/vnd.opensim.sto", "sto"},
    /* by ?format= only: Accept: text/csv is the result's own table */
    {NULL, "text/csv; charset=utf-8; header=present", "schedule"},
};
#define RESULT_FORMATS ((int)(sizeof result_formats / sizeof result_formats[0]))
#define RESULT_NEGOTIATED 3 /* the first three: by Accept */

/* How well the media range range (type/subtype, '*' wildcards) matches type: 3 exact, 2
 * type/wildcard, 1 the full wildcard, 0 not at all. */
static int range_match(const char *range, const char *type)
{
    if (strcmp(range, "*/*") == 0)
        return 1;
    const char *slash = strchr(type, '/');
    size_t tl = (size_t)(slash - type);
    size_t rl = strlen(range);
    if (rl == tl + 2 && strncasecmp(range, type, tl) == 0 && range[tl] == '/' &&
        range[tl + 1] == '*')
        return 2;
    return streq_ci(range, type) ? 3 : 0;
}

/* The representation an Accept header asks for (RFC 9110 §12.5.1): for each, the q of the most
 * specific range that matches it; the highest q > 0 wins, ties in result_formats' order. No
 * Accept: JSON. -1 when none is acceptable. */
static int negotiate_result(const char *accept)
{
    if (accept == NULL || *accept == '\0')
        return 0;
    double q[RESULT_NEGOTIATED];
    int spec[RESULT_NEGOTIATED];
    for (int f = 0; f < RESULT_NEGOTIATED; f++) {
        q[f] = 0.0;
        spec[f] = 0;
    }
    const char *p = accept;
    while (*p != '\0') {
        while (*p == ' ' || *p == '\t' || *p == ',')
            p++;
        size_t n = strcspn(p, ",");
        char item[128];
        snprintf(item, sizeof item, "%.*s", (int)(n < sizeof item ? n : sizeof item - 1), p);
        p += n;
        char *semi = strchr(item, ';');
        double qv = 1.0;
        if (semi != NULL) {
            *semi = '\0';
            for (char *t = semi + 1; *t != '\0'; t++) {
                while (*t == ' ' || *t == '\t')
                    t++;
                if ((t[0] == 'q' || t[0] == 'Q') && t[1] == '=') {
                    char *end = NULL;
                    qv = strtod(t + 2, &end);
                    if (end == t + 2 || !(qv >= 0.0) || qv > 1.0)
                        qv = 0.0; /* malformed: not a preference to honour */
                    break;
                }
                t = strchr(t, ';');
                if (t == NULL)
                    break;
            }
        }
        size_t k = strlen(item);
        while (k > 0 && (item[k - 1] == ' ' || item[k - 1] == '\t'))
            item[--k] = '\0';
        for (int f = 0; f < RESULT_NEGOTIATED; f++) {
            int m = range_match(item, result_formats[f].type);
            if (m > spec[f]) {
                spec[f] = m;
                q[f] = qv;
            }
        }
    }
    int best = -1;
    for (int f = 0; f < RESULT_NEGOTIATED; f++)
        if (q[f] > 0.0 && (best < 0 || q[f] > q[best]))
            best = f;
    return best;
}

static enum MHD_Result on_result(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    const char *qf = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "format");
    int f = -1;
    if (qf != NULL) {
        for (int k = 0; k < RESULT_FORMATS; k++)
            if (strcmp(qf, result_formats[k].name) == 0)
                f = k;
        if (f < 0)
            return problem1(c, r, 400, MYO_E_INVALID, "", "the query parameter 'format' is invalid",
                            "format must be json, csv, sto or schedule");
    }
    struct myo_job *job = find_own_job(h, r);
    if (job == NULL)
        return not_found_job(c, r);
    struct myo_job_view v;
    myo_jobs_view(h->jobs, job, &v);
    myo_jobs_unref(h->jobs, job);
    if (v.result == NULL) {
        char detail[128];
        if (v.status < MYO_JOB_SUCCEEDED)
            snprintf(detail, sizeof detail, "the job is %s: it has no result yet",
                     myo_job_status_str(v.status));
        else
            snprintf(detail, sizeof detail, "the job has %s without a result",
                     myo_job_status_str(v.status));
        myo_job_view_deinit(&v);
        return problem(c, r, 409, detail, NULL, 0, NULL);
    }
    /* a sweep's result is its summary (myo_sweep_encode_summary): JSON, or its rows as CSV */
    static const char summary_head[] = "{\"variants\":";
    bool summary = v.result->len > sizeof summary_head &&
                   memcmp(v.result->text, summary_head, sizeof summary_head - 1) == 0;
    if (f < 0)
        f = negotiate_result(MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Accept"));
    if (summary && f > 1) {
        myo_job_view_deinit(&v);
        return problem(c, r, qf != NULL ? 409 : 406,
                       "a sweep's result is its summary: application/json or text/csv "
                       "(?format=json|csv); each variant's full result is at its own job",
                       NULL, 0, NULL);
    }
    if (f < 0) {
        myo_job_view_deinit(&v);
        return problem(c, r, 406,
                       "no representation of a result matches Accept: application/json, "
                       "text/csv or application/vnd.opensim.sto (or ?format=json|csv|sto)",
                       NULL, 0, NULL);
    }
    char *body = NULL;
    size_t len = 0;
    struct myo_error err;
    myo_error_clear(&err);
    if (f == 0) {
        body = malloc(v.result->len + 1);
        if (body != NULL) {
            memcpy(body, v.result->text, v.result->len);
            body[v.result->len] = '\0';
            len = v.result->len;
        }
    } else if (summary) {
        body = myo_sweep_summary_csv(v.result->text, v.result->len, &err);
        len = body != NULL ? strlen(body) : 0;
        if (body == NULL && err.code != MYO_E_NOMEM)
            err.code = MYO_E_PARSE;
    } else {
        enum myo_export_format ef = f == 1   ? MYO_EXPORT_CSV
                                    : f == 2 ? MYO_EXPORT_STO
                                             : MYO_EXPORT_SCHEDULE;
        body = myo_codec_export_result(v.result->text, v.result->len, ef, &len, &err);
    }
    myo_job_view_deinit(&v);
    if (body == NULL && f == 3 && err.code == MYO_E_PARSE &&
        strcmp(err.pointer, "/stimulation") == 0)
        return problem(c, r, 409,
                       "the job's result has no stimulation schedules: no muscle of its request "
                       "has a stimulation channel",
                       NULL, 0, NULL);
    if (body == NULL)
        return problem(c, r, 500,
                       err.code == MYO_E_PARSE ? "the stored result cannot be rendered"
                                               : "out of memory",
                       NULL, 0, NULL);
    struct MHD_Response *resp = heap_response(body, len, result_formats[f].content_type);
    if (resp == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    MHD_add_response_header(resp, "Vary", "Accept");
    if (f != 0 || qf != NULL) {
        char cd[96];
        snprintf(cd, sizeof cd, "attachment; filename=\"%s.%s\"", r->id,
                 f == 3 ? "schedule.csv" : result_formats[f].name);
        MHD_add_response_header(resp, "Content-Disposition", cd);
    }
    return queue(c, r, 200, resp);
}

/* Whether a body declared with this Content-Type is read: application/json, in any case and
 * with any parameters (RFC 8259 defines none; a charset changes nothing, the body must be
 * UTF-8), or no Content-Type at all (RFC 9110 §8.3 lets the recipient examine the data: it is
 * parsed as JSON). Not the +json types: application/merge-patch+json and the like name other
 * formats than a job. */
static bool json_media_type(const char *ct)
{
    if (ct == NULL)
        return true;
    while (*ct == ' ' || *ct == '\t')
        ct++;
    size_t n = strcspn(ct, "; \t");
    const char *rest = ct + n;
    while (*rest == ' ' || *rest == '\t')
        rest++;
    return n == strlen(CT_JSON) && strncasecmp(ct, CT_JSON, n) == 0 &&
           (*rest == '\0' || *rest == ';');
}

/* 415 for a body of another media type, with Accept-Post naming the one that is read. The
 * client's value is not echoed: a header can carry anything, a token included. */
static enum MHD_Result unsupported_media_type(struct MHD_Connection *c, struct req *r)
{
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    myo_error_list_add(&errors, MYO_E_INVALID, "/headers/Content-Type", "%s",
                       "send the request as application/json (curl --json, or -H "
                       "'Content-Type: application/json')");
    char *doc = myo_codec_encode_problem(415, reason_phrase(415),
                                         "the request body must be application/json", &errors);
    struct MHD_Response *resp = heap_response(doc, doc != NULL ? strlen(doc) : 0, CT_PROBLEM);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "Accept-Post", CT_JSON);
    return queue(c, r, 415, resp);
}

/* The checks made on a POST's headers, before reading its body. MHD_YES with r->responded
 * false means: go on and read the body. */
static enum MHD_Result begin_post(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    if (r->deny != 0)
        return deny(c, r, h);
    if (!json_media_type(MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Type")))
        return unsupported_media_type(c, r);
    char te_buf[64], cl_buf[32];
    const char *te = header_trimmed(c, "Transfer-Encoding", te_buf, sizeof te_buf, NULL);
    if (te != NULL) {
        if (streq_ci(te, "chunked"))
            return problem(c, r, 411,
                           "send the request with a Content-Length: chunked bodies are not "
                           "accepted",
                           NULL, 0, NULL);
        return problem(c, r, 400, "unsupported Transfer-Encoding", NULL, 0, NULL);
    }
    bool cl_cut = false;
    const char *cl = header_trimmed(c, "Content-Length", cl_buf, sizeof cl_buf, &cl_cut);
    uint64_t n = 0;
    if (cl == NULL)
        return problem(c, r, 411, "a Content-Length header is required", NULL, 0, NULL);
    if (cl_cut || !parse_u64(cl, &n))
        return problem(c, r, 400, "the Content-Length header is invalid", NULL, 0, NULL);
    if (n > h->cfg.max_body_bytes) {
        struct myo_error_list errors;
        memset(&errors, 0, sizeof errors);
        myo_error_list_add(&errors, MYO_E_LIMIT, "",
                           "the request has %llu bytes; this server accepts at most %zu",
                           (unsigned long long)n, h->cfg.max_body_bytes);
        return problem(c, r, 413, "the request body exceeds the size limit", &errors, 0, NULL);
    }
    /* an idempotent retry is read even now: it may name a job accepted before (200) */
    bool idempotent = (r->route == ROUTE_JOBS || r->route == ROUTE_SWEEPS) &&
                      MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Idempotency-Key") != NULL;
    if (atomic_load(&h->draining) && !idempotent)
        return problem(c, r, 503, "draining: the daemon is shutting down and takes no new jobs",
                       NULL, 0, NULL);
    /* the bodies held at once are bounded: a flood of uploads waits its turn (503) rather
     * than taking the memory of max_connections bodies */
    size_t want = (size_t)n + 1;
    size_t held = atomic_fetch_add(&h->body_bytes, want);
    r->body_reserved = want;
    if (held + want > h->body_budget) {
        return problem(c, r, 503,
                       "too many request bodies are being received at once: retry in a moment",
                       NULL, 1, NULL);
    }
    r->body_cap = (size_t)n;
    r->body = malloc(r->body_cap + 1);
    if (r->body == NULL)
        return problem(c, r, 500, "out of memory", NULL, 0, NULL);
    return MHD_YES;
}

/* An Idempotency-Key: 1 to 255 printable ASCII characters (space to tilde). */
static bool idempotency_key_valid(const char *k)
{
    size_t n = 0;
    for (; k[n] != '\0'; n++)
        if (n >= 255 || (unsigned char)k[n] < 0x20 || (unsigned char)k[n] > 0x7e)
            return false;
    return n > 0;
}

/* Seconds a client should wait before submitting again when the queue is full. */
static int retry_after_s(struct myo_http *h, const struct myo_jobs_stats *js)
{
    struct myo_pool_stats ps;
    myo_pool_stats(h->pool, &ps);
    int workers = ps.configured > 0 ? ps.configured : 1;
    double est = js->mean_solve_s * ((double)js->queue_depth / workers + 1.0);
    int s = (int)ceil(est);
    return s < 1 ? 1 : s > 60 ? 60 : s;
}

/* initial_state {"kind": "after_job", "job": ID} (codec.h): the result of one of the caller's
 * own finished jobs. Another owner's job is unknown, exactly as for GET /v1/jobs/ID (404);
 * one that has no final state yet is 409. */
struct after_job {
    struct myo_http *h;
    const char *owner;
    int status; /* the HTTP status of a failed lookup, 0 when the job was found */
};

static char *after_job_result(void *user, const char *id, size_t *len,
                              enum myo_codec_job_lookup *why)
{
    struct after_job *aj = user;
    *why = MYO_CODEC_JOB_UNKNOWN;
    aj->status = 404;
    struct myo_job *job = myo_job_id_valid(id) ? myo_jobs_find(aj->h->jobs, id) : NULL;
    if (job != NULL && strcmp(myo_job_owner(job), aj->owner) != 0) {
        myo_jobs_unref(aj->h->jobs, job);
        job = NULL;
    }
    if (job == NULL)
        return NULL;
    struct myo_job_view v;
    myo_jobs_view(aj->h->jobs, job, &v);
    myo_jobs_unref(aj->h->jobs, job);
    char *out = NULL;
    aj->status = 409;
    if (v.status == MYO_JOB_QUEUED || v.status == MYO_JOB_RUNNING) {
        *why = MYO_CODEC_JOB_UNFINISHED;
    } else if (v.result == NULL) {
        *why = MYO_CODEC_JOB_NO_RESULT;
    } else if ((out = malloc(v.result->len + 1)) != NULL) {
        memcpy(out, v.result->text, v.result->len + 1);
        *len = v.result->len;
        *why = MYO_CODEC_JOB_FOUND;
        aj->status = 0;
    } else {
        aj->status = 500;
    }
    myo_job_view_deinit(&v);
    return out;
}

static enum MHD_Result finish_post(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    struct myo_problem *pb = malloc(sizeof *pb);
    struct myo_error_list *errors = malloc(sizeof *errors);
    char *plan = NULL; /* POST /v1/sweeps: the sweep job's request */
    enum MHD_Result rc;
    if (pb == NULL || errors == NULL) {
        rc = problem(c, r, 500, "out of memory", NULL, 0, NULL);
        goto done;
    }
    if (r->route == ROUTE_SOLVE && !take_stream_slot(c, r, h, &rc))
        goto done;
    /* the per-job limits (--max-muscles ...) are checked by the decoder: 422 with a pointer.
     * At most DECODES_AT_ONCE decodes run at once: each may take about twice its body */
    struct after_job aj = {h, r->owner, 0};
    struct myo_codec_jobs lookup = {after_job_result, &aj};
    pthread_mutex_lock(&h->decode_lock);
    while (h->decoding >= DECODES_AT_ONCE)
        pthread_cond_wait(&h->decode_cond, &h->decode_lock);
    h->decoding++;
    pthread_mutex_unlock(&h->decode_lock);
    /* a sweep: every variant decoded as the request it is, into the plan its job stores */
    size_t plan_len = 0;
    double plan_limit_s = 0;
    struct myo_sweep_settings ss = {&h->cfg.limits, &lookup, h->cfg.max_variants};
    enum myo_status st = r->route == ROUTE_SWEEPS
                             ? myo_sweep_plan(r->body, r->body_len, &ss, h->cfg.job_time_limit_s,
                                              &plan, &plan_len, &plan_limit_s, errors)
                             : myo_codec_decode_request_jobs(r->body, r->body_len, &h->cfg.limits,
                                                             &lookup, pb, errors);
    pthread_mutex_lock(&h->decode_lock);
    h->decoding--;
    pthread_cond_signal(&h->decode_cond);
    pthread_mutex_unlock(&h->decode_lock);
    free(r->body);
    r->body = NULL;
    atomic_fetch_sub(&h->body_bytes, r->body_reserved);
    r->body_reserved = 0;
    if (st == MYO_E_PARSE) {
        rc = problem(c, r, 400, "the request is not well-formed JSON", errors, 0, NULL);
        goto done;
    }
    if (st > 0 && aj.status != 0) {
        rc = problem(c, r, aj.status,
                     aj.status == 404   ? "initial_state.job names no job of yours"
                     : aj.status == 409 ? "the job of initial_state.job has no final state"
                                        : "out of memory",
                     errors, 0, NULL);
        goto done;
    }
    if (st == MYO_E_LIMIT && r->route == ROUTE_SWEEPS && errors->count > 0 &&
        (strcmp(errors->items[0].pointer, "/variants") == 0 ||
         strcmp(errors->items[0].pointer, "/grid") == 0)) {
        /* the sweep's size: its variants beyond --max-variants, or a grid of over 16 axes */
        rc = problem(c, r, 413, "the sweep is larger than this server accepts", errors, 0, NULL);
        goto done;
    }
    if (st > 0) {
        rc = problem(c, r, 422,
                     r->route == ROUTE_SWEEPS ? "a variant of the sweep failed validation"
                                              : "the request failed validation",
                     errors, 0, NULL);
        goto done;
    }
    if (st < 0) {
        rc = problem(c, r, 500, myo_status_str(st), NULL, 0, NULL);
        goto done;
    }
    if (r->route != ROUTE_SWEEPS && pb->solver.time_limit_s > h->cfg.job_time_limit_s)
        pb->solver.time_limit_s = h->cfg.job_time_limit_s;
    struct myo_error err;
    myo_error_clear(&err);
    char *canon = r->route == ROUTE_SWEEPS ? plan : myo_codec_encode_request(pb, &err);
    plan = NULL;
    double time_limit_s = r->route == ROUTE_SWEEPS ? plan_limit_s : pb->solver.time_limit_s;
    if (canon == NULL) {
        rc = problem(c, r, 500, err.message, NULL, 0, NULL);
        goto done;
    }
    /* ---- durability: Idempotency-Key, unique per owner (store.h) ---- */
    const char *idem_key = NULL;
    char idem_buf[257];
    if (r->route == ROUTE_JOBS || r->route == ROUTE_SWEEPS) {
        bool cut = false;
        idem_key = header_trimmed(c, "Idempotency-Key", idem_buf, sizeof idem_buf, &cut);
        if (idem_key != NULL && (cut || !idempotency_key_valid(idem_key))) {
            free(canon);
            rc = problem1(c, r, 400, MYO_E_INVALID, "/headers/Idempotency-Key",
                          "the Idempotency-Key header is invalid",
                          "Idempotency-Key must be 1 to 255 printable ASCII characters");
            goto done;
        }
    }
    struct myo_job *job = NULL;
    enum myo_submit sr =
        myo_jobs_submit(h->jobs, canon, strlen(canon), time_limit_s, r->owner, idem_key, &job);
    free(canon);
    if (sr == MYO_SUBMIT_CONFLICT) {
        rc = problem1(c, r, 422, MYO_E_INVALID, "/headers/Idempotency-Key",
                      "the Idempotency-Key was used with another request",
                      "this key belongs to a job submitted with a different body: use a new key");
        goto done;
    }
    if (sr == MYO_SUBMIT_STORE) {
        rc = problem(c, r, 503, "the job store cannot take the job now (see the daemon's log)",
                     NULL, 5, NULL);
        goto done;
    }
    if (sr == MYO_SUBMIT_EXISTS) {
        /* the same key and request again: the job that was made the first time, as it is now */
        snprintf(r->id, sizeof r->id, "%s", myo_job_id(job));
        char loc[64];
        snprintf(loc, sizeof loc, "/v1/jobs/%s", r->id);
        struct myo_job_view v;
        myo_jobs_view(h->jobs, job, &v);
        myo_jobs_unref(h->jobs, job);
        size_t blen = 0;
        char *doc = myo_render_job(&v, &blen);
        myo_job_view_deinit(&v);
        rc = json_at(c, r, 200, doc, blen, loc);
        goto done;
    }
    /* ---- end durability ---- */
    if (sr == MYO_SUBMIT_FULL) {
        struct myo_jobs_stats js;
        myo_jobs_stats(h->jobs, &js);
        char detail[128];
        snprintf(detail, sizeof detail, "the job queue is full (%d jobs): retry later",
                 js.queue_capacity);
        rc = problem(c, r, 503, detail, NULL, retry_after_s(h, &js), NULL);
        goto done;
    }
    if (sr == MYO_SUBMIT_DRAINING) {
        rc = problem(c, r, 503, "draining: the daemon is shutting down and takes no new jobs", NULL,
                     0, NULL);
        goto done;
    }
    if (sr != MYO_SUBMIT_OK) {
        rc = problem(c, r, 500, "out of memory", NULL, 0, NULL);
        goto done;
    }
    snprintf(r->id, sizeof r->id, "%s", myo_job_id(job));
    char location[64];
    snprintf(location, sizeof location, "/v1/jobs/%s", r->id);
    {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, r->route == ROUTE_SWEEPS ? "sweep queued" : "job queued");
        myo_log_str(&l, "job", r->id);
        myo_log_num(&l, "time_limit_s", time_limit_s);
        myo_log_end(&l);
    }
    if (r->route == ROUTE_SOLVE) {
        bool sse = wants_sse(MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Accept"));
        rc = start_stream(c, r, h, job, sse, true, 0, 200, location);
        goto done;
    }
    myo_jobs_unref(h->jobs, job);
    size_t len = 0;
    char *body = myo_render_submitted(r->id, &len);
    rc = json_at(c, r, 202, body, len, location);
done:
    free(plan);
    free(pb);
    free(errors);
    return rc;
}

/* ---- the planning page and CORS (issue #20) ---- */

/* The page's document may run only its own scripts and styles and talk only to its own
 * origin (docs/security.md, The planning page). */
#define PAGE_CSP                                                                                   \
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; connect-src "        \
    "'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"

static enum MHD_Result on_page(struct MHD_Connection *c, struct req *r)
{
    const struct myo_page_file *f = r->file;
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(f->len, (void *)f->data, MHD_RESPMEM_PERSISTENT);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "Content-Type", f->type);
    /* revalidated on every load (no ETag: a reload costs the page's 190 kB, from memory) */
    MHD_add_response_header(resp, "Cache-Control", "no-cache");
    MHD_add_response_header(resp, "Cross-Origin-Resource-Policy", "same-origin");
    if (f->html) {
        MHD_add_response_header(resp, "Content-Security-Policy", PAGE_CSP);
        MHD_add_response_header(resp, "X-Frame-Options", "DENY");
        MHD_add_response_header(resp, "Referrer-Policy", "no-referrer");
        MHD_add_response_header(resp, "Cross-Origin-Opener-Policy", "same-origin");
    }
    return queue(c, r, 200, resp);
}

/* The answer to a CORS preflight from an allowed origin: which methods the path takes and
 * which request headers a client may send; a browser caches it for Max-Age seconds. */
static enum MHD_Result on_preflight(struct MHD_Connection *c, struct req *r)
{
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    if (resp == NULL)
        return MHD_NO;
    MHD_add_response_header(resp, "Access-Control-Allow-Methods", allowed_methods(r->route));
    MHD_add_response_header(resp, "Access-Control-Allow-Headers",
                            "Authorization, Content-Type, Idempotency-Key, Last-Event-ID");
    MHD_add_response_header(resp, "Access-Control-Max-Age", "600");
    return queue(c, r, 204, resp);
}

/* The request's Origin into r->cors_origin when it is one of --cors-origin (exactly, as
 * browsers serialize it: scheme://host[:port]). */
static void cors_check(struct MHD_Connection *c, struct req *r, struct myo_http *h)
{
    r->cors_origin[0] = '\0';
    r->cors_vary = h->cors[0] != NULL;
    const char *origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
    if (origin == NULL)
        return;
    for (char **o = h->cors; *o != NULL; o++) {
        if (strcmp(*o, origin) == 0) {
            snprintf(r->cors_origin, sizeof r->cors_origin, "%s", origin);
            return;
        }
    }
}

/* Answers a request without a body (everything but the two POSTs). */
static enum MHD_Result dispatch(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                                const char *method)
{
    if (r->preflight)
        return on_preflight(c, r);
    if (r->deny != 0)
        return deny(c, r, h);
    if (r->route == ROUTE_NONE)
        return problem(c, r, 404, "no such resource", NULL, 0, NULL);
    if (!method_allowed(r->route, method))
        return problem(c, r, 405, "this method is not allowed here", NULL, 0,
                       allowed_methods(r->route));
    switch (r->route) {
    case ROUTE_LIVEZ:
        return static_json(c, r, 200, "{\"status\":\"ok\"}");
    case ROUTE_READYZ:
        return on_readyz(c, r, h);
    case ROUTE_METRICS:
        return on_metrics(c, r, h);
    case ROUTE_PRESETS:
        return on_presets(c, r, h);
    case ROUTE_JOB:
        return on_job(c, r, h, method);
    case ROUTE_EVENTS:
        return on_events(c, r, h, method);
    case ROUTE_RESULT:
        return on_result(c, r, h);
    case ROUTE_PAGE:
        return on_page(c, r);
    case ROUTE_JOBS:
        return on_list(c, r, h);
    case ROUTE_SOLVE:
    case ROUTE_SWEEPS:
    case ROUTE_NONE:
        break;
    }
    return MHD_NO;
}

static bool is_upload(const struct req *r)
{
    return (r->route == ROUTE_JOBS || r->route == ROUTE_SOLVE || r->route == ROUTE_SWEEPS) &&
           strcmp(r->method, "POST") == 0;
}

/* What the framing check found in the header fields (RFC 9112 §5, §6). */
struct framing {
    bool bad_name;      /* an empty field name or one with a character no token has */
    int content_length; /* Content-Length fields */
    bool cl_differ;     /* ... with different values */
    char cl[32];        /* the first one's value, trimmed */
    bool te;            /* a Transfer-Encoding field */
    size_t bytes;       /* the fields (and query parameters) as they were sent, about */
};

/* RFC 9110 §5.6.2: tchar */
static bool tchar(unsigned char ch)
{
    return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
           (ch != '\0' && strchr("!#$%&'*+-.^_`|~", ch) != NULL);
}

static enum MHD_Result scan_field(void *cls, enum MHD_ValueKind kind, const char *key,
                                  size_t key_size, const char *value, size_t value_size)
{
    struct framing *f = cls;
    f->bytes += key_size + value_size + (kind == MHD_HEADER_KIND ? 4 : 2); /* ": " CRLF, "=&" */
    if (kind != MHD_HEADER_KIND)
        return MHD_YES;
    if (key_size == 0)
        f->bad_name = true;
    for (size_t i = 0; i < key_size; i++)
        if (!tchar((unsigned char)key[i]))
            f->bad_name = true;
    if (key_size == 14 && strncasecmp(key, "Content-Length", 14) == 0) {
        const char *v = value != NULL ? value : "";
        size_t n = value != NULL ? value_size : 0;
        while (n > 0 && (*v == ' ' || *v == '\t')) {
            v++;
            n--;
        }
        while (n > 0 && (v[n - 1] == ' ' || v[n - 1] == '\t'))
            n--;
        if (f->content_length == 0)
            snprintf(f->cl, sizeof f->cl, "%.*s", (int)(n < sizeof f->cl ? n : sizeof f->cl), v);
        else if (n != strlen(f->cl) || strncmp(v, f->cl, n) != 0)
            f->cl_differ = true;
        f->content_length++;
    }
    if (key_size == 17 && strncasecmp(key, "Transfer-Encoding", 17) == 0)
        f->te = true;
    return MHD_YES;
}

/* The head as a whole, before anything else: its size against --max-header-bytes (431; the
 * connection's memory is larger, so that libmicrohttpd can still build the answer) and the
 * framing shapes of request smuggling (RFC 9112 §6.3, §5.1: 400, and the connection is
 * closed): Content-Length fields that disagree, Content-Length beside Transfer-Encoding, a
 * field name that is empty or holds whitespace (`Transfer-Encoding : chunked`). MHD_YES when
 * the request may go on. */
static enum MHD_Result check_head(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                                  bool *answered)
{
    *answered = false;
    struct framing f;
    memset(&f, 0, sizeof f);
    MHD_get_connection_values_n(c, MHD_HEADER_KIND, scan_field, &f);
    MHD_get_connection_values_n(c, MHD_GET_ARGUMENT_KIND, scan_field, &f);
    /* the size libmicrohttpd measured, or (should it not say) what the fields add up to */
    const union MHD_ConnectionInfo *hi =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
    size_t size = hi != NULL && hi->header_size > f.bytes ? hi->header_size : f.bytes;
    if (size > h->cfg.max_header_bytes) {
        *answered = true;
        r->close = true;
        struct myo_error_list errors;
        memset(&errors, 0, sizeof errors);
        myo_error_list_add(&errors, MYO_E_LIMIT, "",
                           "the request line and headers have %zu bytes; this server accepts at "
                           "most %zu",
                           size, h->cfg.max_header_bytes);
        return problem(c, r, 431, "the request's header fields are too large", &errors, 0, NULL);
    }
    const char *why = f.bad_name    ? "a header field name is empty or not a token (RFC 9110 §5.1)"
                      : f.cl_differ ? "Content-Length fields with different values"
                      : f.te && f.content_length > 0 ? "both Transfer-Encoding and Content-Length"
                                                     : NULL;
    if (why == NULL)
        return MHD_YES;
    *answered = true;
    r->close = true;
    return problem(c, r, 400, why, NULL, 0, NULL);
}

/* The first call, with the headers. An upload is checked now, before its body is read. Any
 * other request is answered on the next call, once libmicrohttpd has the whole request
 * (answering earlier makes it close the connection) -- unless it announces a body, which is
 * then not worth reading: answered now, and the connection closes. */
static enum MHD_Result begin(struct MHD_Connection *c, struct req *r, struct myo_http *h,
                             const char *url, const char *method)
{
    r->route = parse_route(url, r->id);
    if (r->route == ROUTE_NONE && (r->file = myo_page_find(h->page, url)) != NULL)
        r->route = ROUTE_PAGE;
    cors_check(c, r, h);
    bool answered = false;
    enum MHD_Result rc = check_head(c, r, h, &answered);
    if (answered)
        return rc;
    /* a preflight carries no credentials: answered before authorize() (a request of any other
     * origin goes on and is answered as any OPTIONS is: 405, or 401 with tokens) */
    r->preflight =
        strcmp(method, "OPTIONS") == 0 && r->cors_origin[0] != '\0' && r->route != ROUTE_NONE &&
        r->route != ROUTE_PAGE &&
        MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Access-Control-Request-Method") != NULL;
    authorize(c, r, h);
    if (is_upload(r))
        return begin_post(c, r, h);
    const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Length");
    const char *te = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Transfer-Encoding");
    if (te != NULL || (cl != NULL && strcmp(cl, "0") != 0))
        return dispatch(c, r, h, method);
    return MHD_YES;
}

static enum MHD_Result on_access(void *cls, struct MHD_Connection *c, const char *url,
                                 const char *method, const char *version, const char *upload,
                                 size_t *upload_size, void **con_cls)
{
    struct myo_http *h = cls;
    struct req *r = *con_cls;
    if (r == NULL) {
        r = calloc(1, sizeof *r);
        if (r == NULL)
            return MHD_NO;
        *con_cls = r;
        r->start = myo_log_mono_s();
        snprintf(r->method, sizeof r->method, "%s", method);
        snprintf(r->path, sizeof r->path, "%s", url);
        const union MHD_ConnectionInfo *ci =
            MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
        if (ci != NULL && ci->client_addr != NULL) {
            const struct sockaddr *sa = ci->client_addr;
            if (sa->sa_family == AF_INET)
                inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr,
                          r->remote, sizeof r->remote);
            else if (sa->sa_family == AF_INET6)
                inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr,
                          r->remote, sizeof r->remote);
            struct sockaddr_storage ss;
            memset(&ss, 0, sizeof ss);
            memcpy(&ss, sa,
                   sa->sa_family == AF_INET6 ? sizeof(struct sockaddr_in6)
                                             : sizeof(struct sockaddr_in));
            r->loopback = is_loopback(&ss);
        }
        return begin(c, r, h, url, method);
    }
    if (r->responded) {
        *upload_size = 0; /* a response is queued already: the rest of the body is dropped */
        return MHD_YES;
    }
    if (*upload_size > 0 && r->body == NULL) {
        *upload_size = 0; /* never: a request with a body is answered at its first call */
        return MHD_YES;
    }
    if (*upload_size > 0) {
        size_t n = *upload_size;
        if (n > r->body_cap - r->body_len)
            n = r->body_cap - r->body_len; /* never: Content-Length bounds the body */
        memcpy(r->body + r->body_len, upload, n);
        r->body_len += n;
        *upload_size = 0;
        return MHD_YES;
    }
    if (is_upload(r))
        return finish_post(c, r, h);
    return dispatch(c, r, h, method);
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode toe)
{
    struct myo_http *h = cls;
    struct req *r = *con_cls;
    if (r == NULL)
        return;
    *con_cls = NULL;
    if (r->status > 0 && r->status < MYO_HTTP_CODES)
        atomic_fetch_add(&h->by_code[r->status], 1);
    bool server_error = r->status >= 500;
    struct myo_log_line l;
    myo_log_begin(&l, server_error ? MYO_LOG_WARN : MYO_LOG_INFO, "request");
    myo_log_str(&l, "method", r->method);
    myo_log_str(&l, "path", r->path);
    if (r->status > 0)
        myo_log_int(&l, "status", r->status);
    else
        myo_log_str(&l, "status", NULL);
    if (r->id[0] != '\0')
        myo_log_str(&l, "job", r->id);
    myo_log_num(&l, "duration_ms", (myo_log_mono_s() - r->start) * 1e3);
    if (r->remote[0] != '\0')
        myo_log_str(&l, "remote", r->remote);
    if (toe != MHD_REQUEST_TERMINATED_COMPLETED_OK) {
        const char *why = toe == MHD_REQUEST_TERMINATED_TIMEOUT_REACHED   ? "timeout"
                          : toe == MHD_REQUEST_TERMINATED_CLIENT_ABORT    ? "client_abort"
                          : toe == MHD_REQUEST_TERMINATED_DAEMON_SHUTDOWN ? "shutdown"
                          : toe == MHD_REQUEST_TERMINATED_READ_ERROR      ? "read_error"
                          : toe == MHD_REQUEST_TERMINATED_WITH_ERROR      ? "error"
                                                                          : "other";
        myo_log_str(&l, "terminated", why);
    }
    myo_log_end(&l);
    if (r->stream_slot)
        myo_clients_stream_close(h->clients, r->client);
    /* the next request on this connection has its own deadline */
    deadline_set(c, myo_log_mono_s() + h->cfg.connection_timeout_s);
    free(r->body);
    if (r->body_reserved > 0)
        atomic_fetch_sub(&h->body_bytes, r->body_reserved);
    free(r);
}

/* The request deadline's list (see struct conn). Without memory for an entry, the connection
 * simply has no deadline (its idle timeout still holds). */
static void conn_opened(struct myo_http *h, struct MHD_Connection *c, void **socket_context)
{
    const union MHD_ConnectionInfo *fi =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    struct conn *k = fi != NULL ? calloc(1, sizeof *k) : NULL;
    if (k == NULL)
        return;
    k->fd = fi->connect_fd;
    atomic_init(&k->deadline, myo_log_mono_s() + h->cfg.connection_timeout_s);
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    if (ci != NULL && ci->client_addr != NULL) {
        const struct sockaddr *sa = ci->client_addr;
        if (sa->sa_family == AF_INET)
            inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, k->remote,
                      sizeof k->remote);
        else if (sa->sa_family == AF_INET6)
            inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr,
                      k->remote, sizeof k->remote);
    }
    pthread_mutex_lock(&h->conns_lock);
    k->next = h->conns;
    if (h->conns != NULL)
        h->conns->prev = k;
    h->conns = k;
    pthread_mutex_unlock(&h->conns_lock);
    *socket_context = k;
}

static void conn_closed(struct myo_http *h, void **socket_context)
{
    struct conn *k = *socket_context;
    if (k == NULL)
        return;
    *socket_context = NULL;
    pthread_mutex_lock(&h->conns_lock);
    if (k->prev != NULL)
        k->prev->next = k->next;
    else
        h->conns = k->next;
    if (k->next != NULL)
        k->next->prev = k->prev;
    pthread_mutex_unlock(&h->conns_lock);
    free(k);
}

static void on_connection(void *cls, struct MHD_Connection *c, void **socket_context,
                          enum MHD_ConnectionNotificationCode toe)
{
    struct myo_http *h = cls;
    if (toe == MHD_CONNECTION_NOTIFY_STARTED) {
        atomic_fetch_add(&h->connections_open, 1);
        atomic_fetch_add(&h->connections_total, 1);
        conn_opened(h, c, socket_context);
    } else {
        atomic_fetch_sub(&h->connections_open, 1);
        conn_closed(h, socket_context);
    }
}

static void on_mhd_log(void *cls, const char *fmt, va_list ap)
{
    char msg[512];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t n = strlen(msg);
    while (n > 0 && (msg[n - 1] == '\n' || msg[n - 1] == ' '))
        msg[--n] = '\0';
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_WARN, "libmicrohttpd");
    myo_log_str(&l, "error", msg);
    myo_log_end(&l);
}

/* HOST:PORT or [V6]:PORT into a socket address. */
static enum myo_status resolve(const char *listen, struct sockaddr_storage *ss, socklen_t *sl,
                               struct myo_error *err)
{
    char host[256];
    const char *port;
    if (listen[0] == '[') {
        const char *close = strchr(listen, ']');
        if (close == NULL || close[1] != ':')
            return myo_error_set(err, MYO_E_INVALID, "", "--listen %s: expected [ADDRESS]:PORT",
                                 listen);
        snprintf(host, sizeof host, "%.*s", (int)(close - listen - 1), listen + 1);
        port = close + 2;
    } else {
        const char *colon = strrchr(listen, ':');
        if (colon == NULL)
            return myo_error_set(err, MYO_E_INVALID, "", "--listen %s: expected HOST:PORT", listen);
        snprintf(host, sizeof host, "%.*s", (int)(colon - listen), listen);
        port = colon + 1;
    }
    uint64_t pn;
    if (!parse_u64(port, &pn) || pn > 65535)
        return myo_error_set(err, MYO_E_INVALID, "", "--listen %s: bad port", listen);
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int rc = getaddrinfo(host[0] != '\0' ? host : NULL, port, &hints, &res);
    if (rc != 0 || res == NULL)
        return myo_error_set(err, MYO_E_INVALID, "", "--listen %s: %s", listen, gai_strerror(rc));
    memcpy(ss, res->ai_addr, res->ai_addrlen);
    *sl = res->ai_addrlen;
    freeaddrinfo(res);
    return MYO_OK;
}

/* ---- access control at start (issue #4) ---- */

static bool is_loopback(const struct sockaddr_storage *ss)
{
    if (ss->ss_family == AF_INET) {
        const struct sockaddr_in *a = (const struct sockaddr_in *)(const void *)ss;
        return (ntohl(a->sin_addr.s_addr) >> 24) == 127;
    }
    if (ss->ss_family == AF_INET6) {
        const struct sockaddr_in6 *a = (const struct sockaddr_in6 *)(const void *)ss;
        if (IN6_IS_ADDR_LOOPBACK(&a->sin6_addr))
            return true;
        return IN6_IS_ADDR_V4MAPPED(&a->sin6_addr) && a->sin6_addr.s6_addr[12] == 127;
    }
    return false;
}

/* The memory of a connection for a header limit of max_header (see myo_http_start). */
static size_t connection_memory(size_t max_header)
{
    return 3 * max_header + ((size_t)32 << 10);
}

static void free_http(struct myo_http *h)
{
    pthread_cond_destroy(&h->conns_cond);
    pthread_mutex_destroy(&h->conns_lock);
    pthread_cond_destroy(&h->decode_cond);
    pthread_mutex_destroy(&h->decode_lock);
    myo_clients_free(h->clients);
    free(h->tls_cert);
    if (h->tls_key != NULL) {
        memset(h->tls_key, 0, strlen(h->tls_key));
        free(h->tls_key);
    }
    free(h->presets);
    myo_page_free(h->page);
    for (char **o = h->cors; o != NULL && *o != NULL; o++)
        free(*o);
    free(h->cors);
    free(h);
}

/* The loopback rule, the client table and the TLS material. */
static enum myo_status access_setup(struct myo_http *h, const struct myo_http_config *cfg,
                                    const struct sockaddr_storage *ss, struct myo_error *err)
{
    h->loopback = is_loopback(ss);
    if (cfg->auth == NULL && !h->loopback && !cfg->allow_public)
        return myo_error_set(err, MYO_E_INVALID, "",
                             "refusing to listen on %s without authentication: give "
                             "--auth-tokens FILE, listen on a loopback address, or pass "
                             "--insecure-no-auth",
                             cfg->listen);
    if ((cfg->tls_cert == NULL) != (cfg->tls_key == NULL))
        return myo_error_set(err, MYO_E_INVALID, "", "TLS needs both a certificate and a key");
    if (cfg->tls_cert != NULL) {
        h->tls_cert = strdup(cfg->tls_cert);
        h->tls_key = strdup(cfg->tls_key);
        if (h->tls_cert == NULL || h->tls_key == NULL)
            return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    }
    h->cfg.tls_cert = h->tls_cert;
    h->cfg.tls_key = h->tls_key;
    if (h->cfg.max_header_bytes == 0)
        h->cfg.max_header_bytes = (size_t)32 << 10;
    if (h->cfg.limits.max_muscles == 0) /* a config that did not say: the library's defaults */
        myo_limits_default(&h->cfg.limits);
    if (myo_clients_new(&cfg->clients, &h->clients) != MYO_OK)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    return MYO_OK;
}

/* The page's files (page.h) and a copy of the CORS origins. */
static enum myo_status page_cors_setup(struct myo_http *h, const struct myo_http_config *cfg,
                                       struct myo_error *err)
{
    size_t n = 0;
    while (cfg->cors_origins != NULL && cfg->cors_origins[n] != NULL)
        n++;
    h->cors = calloc(n + 1, sizeof *h->cors);
    if (h->cors == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    for (size_t i = 0; i < n; i++)
        if ((h->cors[i] = strdup(cfg->cors_origins[i])) == NULL)
            return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    h->cfg.cors_origins = NULL; /* the caller's: not kept */
    const char *missing = NULL;
    enum myo_status st = myo_page_new(cfg->asset_dir, &h->page, &missing, err);
    if (st != MYO_OK)
        return st;
    h->cfg.asset_dir = myo_page_asset_dir(h->page);
    if (missing != NULL) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_WARN,
                      "the page's charting library is missing: the page cannot plot (install "
                      "libjs-dygraphs, or give --asset-dir)");
        myo_log_str(&l, "asset_dir", h->cfg.asset_dir);
        myo_log_str(&l, "file", missing);
        myo_log_end(&l);
    }
    return MYO_OK;
}

enum myo_status myo_http_start(const struct myo_http_config *cfg, struct myo_jobs *jobs,
                               struct myo_pool *pool, struct myo_http **out, struct myo_error *err)
{
    struct myo_http *h = calloc(1, sizeof *h);
    if (h == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    h->cfg = *cfg;
    snprintf(h->listen, sizeof h->listen, "%s", cfg->listen);
    snprintf(h->version, sizeof h->version, "%s", cfg->version != NULL ? cfg->version : "");
    h->cfg.listen = h->listen;
    h->cfg.version = h->version;
    if (h->cfg.max_variants < 1 || h->cfg.max_variants > MYO_SWEEP_VARIANTS_CEILING)
        h->cfg.max_variants = MYO_SWEEP_VARIANTS_DEFAULT;
    /* a heartbeat must come well before libmicrohttpd's idle timeout */
    if (cfg->connection_timeout_s > 0 && h->cfg.heartbeat_s > cfg->connection_timeout_s / 2.0)
        h->cfg.heartbeat_s = cfg->connection_timeout_s / 2.0;
    h->jobs = jobs;
    h->pool = pool;
    h->started = myo_log_mono_s();
    pthread_mutex_init(&h->conns_lock, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&h->conns_cond, &ca);
    pthread_condattr_destroy(&ca);
    pthread_mutex_init(&h->decode_lock, NULL);
    pthread_cond_init(&h->decode_cond, NULL);
    atomic_init(&h->body_bytes, 0);
    h->body_budget = 4 * cfg->max_body_bytes + 4 > BODY_BUDGET_MIN ? 4 * cfg->max_body_bytes + 4
                                                                   : BODY_BUDGET_MIN;
    atomic_init(&h->draining, false);
    h->presets = myo_codec_encode_presets(err);
    if (h->presets == NULL) {
        free_http(h);
        return err != NULL ? err->code : MYO_E_INTERNAL;
    }
    h->presets_len = strlen(h->presets);
    if (page_cors_setup(h, cfg, err) != MYO_OK) {
        free_http(h);
        return err != NULL ? err->code : MYO_E_INTERNAL;
    }

    struct sockaddr_storage ss;
    socklen_t sl = 0;
    enum myo_status st = resolve(cfg->listen, &ss, &sl, err);
    if (st == MYO_OK)
        st = access_setup(h, cfg, &ss, err);
    if (st != MYO_OK) {
        free_http(h);
        return st;
    }
    unsigned flags = MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD |
                     MHD_USE_POLL | MHD_USE_ERROR_LOG;
    if (ss.ss_family == AF_INET6)
        flags |= MHD_USE_IPv6;
    /* TLS and the connection's memory, issue #4. The memory holds the read buffer (the head
     * and then the body as it arrives), libmicrohttpd's record of every header field and
     * query parameter (about 50 bytes each) and the response head it builds: with only the
     * header limit, a head near that limit was accepted and its answer could not be built
     * (issue #18). The limit itself is check_head()'s, on the head's size. */
    struct MHD_OptionItem extra[4];
    int ne = 0;
    extra[ne++] =
        (struct MHD_OptionItem){MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                                (intptr_t)connection_memory(h->cfg.max_header_bytes), NULL};
    if (h->tls_cert != NULL) {
        flags |= MHD_USE_TLS;
        extra[ne++] = (struct MHD_OptionItem){MHD_OPTION_HTTPS_MEM_CERT, 0, h->tls_cert};
        extra[ne++] = (struct MHD_OptionItem){MHD_OPTION_HTTPS_MEM_KEY, 0, h->tls_key};
    }
    extra[ne] = (struct MHD_OptionItem){MHD_OPTION_END, 0, NULL};
    h->daemon = MHD_start_daemon(
        flags, 0, NULL, NULL, on_access, h, MHD_OPTION_EXTERNAL_LOGGER, on_mhd_log, h,
        MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss, MHD_OPTION_CONNECTION_TIMEOUT,
        cfg->connection_timeout_s, MHD_OPTION_CONNECTION_LIMIT, cfg->max_connections,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, cfg->max_per_ip, MHD_OPTION_NOTIFY_COMPLETED,
        on_completed, h, MHD_OPTION_NOTIFY_CONNECTION, on_connection, h,
        MHD_OPTION_THREAD_STACK_SIZE, THREAD_STACK, MHD_OPTION_LISTEN_BACKLOG_SIZE, 256u,
        MHD_OPTION_ARRAY, extra, MHD_OPTION_END);
    if (h->daemon == NULL) {
        free_http(h);
        return myo_error_set(err, MYO_E_INTERNAL, "",
                             cfg->tls_cert != NULL
                                 ? "cannot listen on %s (in use, not a local address, or a TLS "
                                   "certificate and key that do not load or match?)"
                                 : "cannot listen on %s (in use, or not a local address?)",
                             cfg->listen);
    }
    const union MHD_DaemonInfo *di = MHD_get_daemon_info(h->daemon, MHD_DAEMON_INFO_BIND_PORT);
    h->port = di != NULL ? di->port : 0;
    if (pthread_create(&h->watchdog, NULL, watchdog_main, h) != 0) {
        MHD_stop_daemon(h->daemon);
        free_http(h);
        return myo_error_set(err, MYO_E_INTERNAL, "", "cannot start a thread");
    }
    h->watchdog_on = true;
    *out = h;
    return MYO_OK;
}

int myo_http_port(const struct myo_http *h)
{
    return h->port;
}

bool myo_http_loopback(const struct myo_http *h)
{
    return h->loopback;
}

void myo_http_set_draining(struct myo_http *h)
{
    atomic_store(&h->draining, true);
}

const char *myo_http_asset_dir(const struct myo_http *h)
{
    return myo_page_asset_dir(h->page);
}

size_t myo_http_page_bytes(const struct myo_http *h)
{
    return myo_page_bytes(h->page);
}

long myo_http_streams(struct myo_http *h)
{
    return atomic_load(&h->streams_open);
}

void myo_http_stop(struct myo_http *h)
{
    if (h == NULL)
        return;
    if (h->watchdog_on) {
        pthread_mutex_lock(&h->conns_lock);
        h->watchdog_stop = true;
        pthread_cond_signal(&h->conns_cond);
        pthread_mutex_unlock(&h->conns_lock);
        pthread_join(h->watchdog, NULL);
    }
    MHD_stop_daemon(h->daemon);
    free_http(h);
}
