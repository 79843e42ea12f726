/* tests/fuzz/fuzz_http.c — libFuzzer target: myoshared's HTTP request handling, for real.
 *
 * On the first input the real HTTP server of src/http/http.c starts on 127.0.0.1 port 0,
 * with bearer tokens (FUZZ_TOKEN and a hashed one), per-client rate and stream limits and
 * small per-job limits, over the real job table. There is no worker pool: a stub runs every
 * queued job at once (one progress record, then failed, or cancelled when asked), so streams
 * end. Each input is sent as raw bytes on a fresh TCP connection, which is then half-closed;
 * the whole answer is read until the server closes, and checked:
 *   - it is a sequence of well-formed HTTP/1.x responses (status line, headers, a body framed
 *     by Content-Length or chunked encoding), and the server closes within 10 s;
 *   - every 4xx/5xx of ours (marked by Cache-Control: no-store; no-cache for the page) is an
 *     application/problem+json object whose "status" is the response's status; a 401 carries
 *     WWW-Authenticate: Bearer realm="myoshare", a 405 an Allow header, a 429 a Retry-After;
 *     every 200/202 JSON body parses;
 *   - libmicrohttpd's own refusals (malformed request line, oversize header) are 4xx/5xx;
 *   - no token ever appears in an answer.
 * Any violation aborts with the answer printed. The replay build (suite 'fuzz') runs the
 * committed corpus tests/fuzz/corpus-http/ through the same checks.
 */
#include <arpa/inet.h>
#include <cjson/cJSON.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "http/auth.h"
#include "http/http.h"
#include "jobs/jobs.h"
#include "jobs/pool.h"
#include "log/log.h"

#define FUZZ_TOKEN "fuzz-token-0123456789"
#define FUZZ_TOKEN2 "second-token"
#define ANSWER_MAX ((size_t)8 << 20)
#define DEADLINE_S 10.0

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* ---- the stub pool: what http.c asks of a pool, and a "worker" that finishes jobs ---- */

void myo_pool_stats(struct myo_pool *pool, struct myo_pool_stats *stats)
{
    memset(stats, 0, sizeof *stats);
    stats->configured = stats->alive = stats->ready = 1;
}

const char *myo_restart_reason_str(enum myo_restart_reason reason)
{
    static const char *const names[MYO_RESTART_REASONS] = {"crash", "time_limit", "cancel",
                                                           "protocol", "shutdown"};
    return reason >= 0 && reason < MYO_RESTART_REASONS ? names[reason] : "unknown";
}

void myo_pool_wake(void *user)
{
    struct myo_jobs *jobs = user;
    struct myo_blob *request = NULL;
    double limit = 0;
    uint64_t serial = 0;
    struct myo_job *job;
    while ((job = myo_jobs_take(jobs, &request, &limit, &serial)) != NULL) {
        myo_blob_unref(request);
        static const char progress[] = "{\"iteration\":1,\"pass\":1,\"objective\":1,"
                                       "\"inf_pr\":0,\"inf_du\":0,\"elapsed_s\":0}";
        myo_jobs_progress(jobs, job, progress, sizeof progress - 1);
        if (myo_jobs_cancel_requested(jobs, job))
            myo_jobs_finish(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE, "", NULL, 0);
        else
            myo_jobs_finish(jobs, job, MYO_JOB_FAILED, MYO_REASON_SOLVER_ERROR,
                            "fuzz: no solver here", NULL, 0);
        myo_jobs_unref(jobs, job);
    }
}

/* ---- the server, started once ---- */

static int port;
static struct myo_jobs *jobs;
static struct myo_http *http;
static struct myo_auth *auth;

static void die(const char *what, const uint8_t *answer, size_t len)
{
    fprintf(stderr, "fuzz_http: %s\n--- answer (%zu bytes) ---\n%.*s\n---\n", what, len,
            (int)(len > 4000 ? 4000 : len), answer != NULL ? (const char *)answer : "");
    abort();
}

static void start(void)
{
    myo_log_set_level(MYO_LOG_ERROR); /* the access log at fuzzing speed is only noise */
    char dir[] = "/tmp/fuzz-http-XXXXXX";
    if (mkdtemp(dir) == NULL)
        die("mkdtemp", NULL, 0);
    char path[64];
    snprintf(path, sizeof path, "%s/tokens", dir);
    FILE *f = fopen(path, "w");
    uint8_t d[MYO_SHA256_LEN];
    char hex[MYO_OWNER_LEN + 1];
    myo_sha256(FUZZ_TOKEN2, strlen(FUZZ_TOKEN2), d);
    myo_sha256_hex(d, hex);
    if (f == NULL || fprintf(f, "# fuzz\n%s\nsha256:%s\n", FUZZ_TOKEN, hex) < 0 || fclose(f) != 0)
        die("cannot write the token file", NULL, 0);
    struct myo_error err;
    if (myo_auth_new(path, &auth, &err) != MYO_OK)
        die(err.message, NULL, 0);
    unlink(path);
    rmdir(dir);
    struct myo_jobs_config jc = {.queue_size = 16, .max_finished = 64, .max_events = 64};
    if (myo_jobs_new(&jc, &jobs) != MYO_OK)
        die("myo_jobs_new", NULL, 0);
    myo_jobs_set_notify(jobs, myo_pool_wake, jobs);
    struct myo_http_config hc = {
        .listen = "127.0.0.1:0",
        .connection_timeout_s = 3,
        .max_connections = 64,
        .max_per_ip = 0,
        .max_body_bytes = 1 << 16,
        .job_time_limit_s = 10,
        .heartbeat_s = 0.05,
        .version = "fuzz",
        .auth = auth,
        .max_header_bytes = 8192,
        .clients = {2000, 2000, 2},
        /* CORS (issue #20): the preflight and the allowed-origin headers are reached too */
        .cors_origins = (const char *const[]){"http://front.example", NULL},
    };
    myo_limits_default(&hc.limits);
    hc.limits.max_muscles = 8;
    hc.limits.max_intervals = 500;
    hc.limits.max_horizon_s = 100;
    hc.limits.max_time_limit_s = 60; /* a request's default; the seed asks for 100 */
    if (myo_http_start(&hc, jobs, NULL, &http, &err) != MYO_OK)
        die(err.message, NULL, 0);
    port = myo_http_port(http);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Sends data and reads the whole answer, until the server closes. */
static uint8_t *exchange(const uint8_t *data, size_t size, size_t *len)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)port);
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0)
        die("cannot connect to the server", NULL, 0);
    size_t cap = 1 << 16, n = 0, sent = 0;
    uint8_t *buf = malloc(cap + 1);
    if (buf == NULL)
        die("out of memory", NULL, 0);
    double deadline = now_s() + DEADLINE_S;
    bool wr_open = true;
    for (;;) {
        if (wr_open && sent == size) {
            shutdown(fd, SHUT_WR);
            wr_open = false;
        }
        struct pollfd p = {fd, (short)(POLLIN | (wr_open ? POLLOUT : 0)), 0};
        int ms = (int)((deadline - now_s()) * 1e3);
        if (ms <= 0)
            die("the server did not close the connection within 10 s", buf, n);
        int rc = poll(&p, 1, ms);
        if (rc < 0 && errno == EINTR)
            continue;
        if (rc <= 0)
            continue;
        if (wr_open && (p.revents & POLLOUT)) {
            ssize_t k = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
            if (k > 0)
                sent += (size_t)k;
            else if (k < 0 && errno != EAGAIN && errno != EINTR)
                wr_open = false; /* the server closed: it answered already, or refused */
        }
        if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
            if (n == cap) {
                if (cap >= ANSWER_MAX)
                    die("an answer of more than 8 MiB", buf, n);
                uint8_t *b = realloc(buf, cap * 2 + 1);
                if (b == NULL)
                    die("out of memory", NULL, 0);
                buf = b;
                cap *= 2;
            }
            ssize_t k = recv(fd, buf + n, cap - n, 0);
            if (k == 0 || (k < 0 && errno != EAGAIN && errno != EINTR))
                break; /* closed (or reset after answering a request it would not read) */
            if (k > 0)
                n += (size_t)k;
        }
    }
    close(fd);
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* ---- checking an answer ---- */

struct head {
    int status;
    const char *content_type, *cache_control, *www_auth, *allow, *retry_after, *te, *cl;
    size_t ct_len, cc_len, wa_len, te_len, cl_len;
};

static const uint8_t *find(const uint8_t *p, const uint8_t *end, const char *s)
{
    size_t k = strlen(s);
    for (; p + k <= end; p++)
        if (memcmp(p, s, k) == 0)
            return p;
    return NULL;
}

static bool header_is(const char *v, size_t n, const char *want)
{
    return n == strlen(want) && strncasecmp(v, want, n) == 0;
}

/* Parses one response head at *p; returns false at a malformed one. */
static bool parse_head(const uint8_t **pp, const uint8_t *end, struct head *h)
{
    const uint8_t *p = *pp;
    memset(h, 0, sizeof *h);
    const uint8_t *eoh = find(p, end, "\r\n\r\n");
    if (eoh == NULL || end - p < 12 || memcmp(p, "HTTP/1.", 7) != 0 || (p[7] != '0' && p[7] != '1'))
        return false;
    if (p[8] != ' ' || p[9] < '1' || p[9] > '5' || p[10] < '0' || p[10] > '9' || p[11] < '0' ||
        p[11] > '9')
        return false;
    h->status = (p[9] - '0') * 100 + (p[10] - '0') * 10 + (p[11] - '0');
    const uint8_t *line = find(p, eoh + 2, "\r\n") + 2;
    while (line < eoh + 2) {
        const uint8_t *le = find(line, eoh + 2, "\r\n");
        const uint8_t *colon = memchr(line, ':', (size_t)(le - line));
        if (colon == NULL || colon == line)
            return false;
        const char *v = (const char *)colon + 1;
        while (*v == ' ')
            v++;
        size_t vn = (size_t)((const char *)le - v);
        size_t kn = (size_t)(colon - line);
        const char *k = (const char *)line;
#define HDR(name, field, len_field)                                                                \
    if (kn == strlen(name) && strncasecmp(k, name, kn) == 0) {                                     \
        h->field = v;                                                                              \
        h->len_field = vn;                                                                         \
    }
        HDR("Content-Type", content_type, ct_len)
        HDR("Cache-Control", cache_control, cc_len)
        HDR("WWW-Authenticate", www_auth, wa_len)
        HDR("Transfer-Encoding", te, te_len)
        HDR("Content-Length", cl, cl_len)
        if (kn == 5 && strncasecmp(k, "Allow", 5) == 0)
            h->allow = v;
        if (kn == 11 && strncasecmp(k, "Retry-After", 11) == 0)
            h->retry_after = v;
#undef HDR
        line = le + 2;
    }
    *pp = eoh + 4;
    return true;
}

/* The body of a response at *pp (framed by its head); false when the framing is broken. */
static bool read_body(const uint8_t **pp, const uint8_t *end, const struct head *h, uint8_t **body,
                      size_t *body_len)
{
    const uint8_t *p = *pp;
    *body = NULL;
    *body_len = 0;
    if (h->status < 200 || h->status == 204 || h->status == 304)
        return true;
    if (h->te != NULL && header_is(h->te, h->te_len, "chunked")) {
        size_t cap = 4096, n = 0;
        uint8_t *b = malloc(cap);
        for (;;) {
            const uint8_t *le = find(p, end, "\r\n");
            if (le == NULL || b == NULL) {
                free(b);
                return false;
            }
            char *stop;
            unsigned long k = strtoul((const char *)p, &stop, 16);
            if (stop == (const char *)p || (uint64_t)(end - le - 2) < k + 2) {
                free(b);
                return false;
            }
            if (k == 0) {
                /* no trailers from us: the last chunk is followed by the final CRLF */
                if (memcmp(le + 2, "\r\n", 2) != 0) {
                    free(b);
                    return false;
                }
                p = le + 4;
                break;
            }
            if (n + k > cap) {
                while (n + k > cap)
                    cap *= 2;
                uint8_t *nb = realloc(b, cap);
                if (nb == NULL) {
                    free(b);
                    return false;
                }
                b = nb;
            }
            memcpy(b + n, le + 2, k);
            n += k;
            if (memcmp(le + 2 + k, "\r\n", 2) != 0) {
                free(b);
                return false;
            }
            p = le + 4 + k;
        }
        *body = b;
        *body_len = n;
        *pp = p;
        return true;
    }
    if (h->cl == NULL) {
        /* no framing (a stream to an HTTP/1.0 client): the body runs to the close */
        *body_len = (size_t)(end - p);
        *body = malloc(*body_len + 1);
        if (*body == NULL)
            return false;
        memcpy(*body, p, *body_len);
        (*body)[*body_len] = '\0';
        *pp = end;
        return true;
    }
    unsigned long long k = strtoull(h->cl, NULL, 10);
    /* a HEAD response announces a length without a body: the next response (or the close)
     * follows at once */
    if (k > 0 && (p == end || ((uint64_t)(end - p) >= 7 && memcmp(p, "HTTP/1.", 7) == 0)))
        return true;
    if ((uint64_t)(end - p) < k)
        return false;
    *body = malloc(k + 1);
    if (*body == NULL)
        return false;
    memcpy(*body, p, k);
    (*body)[k] = '\0';
    *body_len = k;
    *pp = p + k;
    return true;
}

static void check_problem(const struct head *h, const uint8_t *body, size_t len,
                          const uint8_t *answer, size_t alen)
{
    if (h->content_type == NULL ||
        !header_is(h->content_type, h->ct_len, "application/problem+json"))
        die("a 4xx/5xx of ours that is not application/problem+json", answer, alen);
    if (body == NULL)
        return; /* HEAD */
    cJSON *doc = cJSON_ParseWithLength((const char *)body, len);
    const cJSON *st = cJSON_GetObjectItemCaseSensitive(doc, "status");
    const cJSON *title = cJSON_GetObjectItemCaseSensitive(doc, "title");
    bool ok = cJSON_IsObject(doc) && cJSON_IsNumber(st) && st->valueint == h->status &&
              cJSON_IsString(title);
    cJSON_Delete(doc);
    if (!ok)
        die("a problem document without the response's status and a title", answer, alen);
    if (h->status == 401 &&
        (h->www_auth == NULL || strncmp(h->www_auth, "Bearer realm=\"myoshare\"", 23) != 0))
        die("a 401 without WWW-Authenticate: Bearer realm=\"myoshare\"", answer, alen);
    if (h->status == 405 && h->allow == NULL)
        die("a 405 without Allow", answer, alen);
    if (h->status == 429 && h->retry_after == NULL)
        die("a 429 without Retry-After", answer, alen);
}

static void check_answer(const uint8_t *a, size_t n)
{
    const uint8_t *end = a + n;
    if (find(a, end, FUZZ_TOKEN) != NULL || find(a, end, FUZZ_TOKEN2) != NULL)
        die("a token in the answer", a, n);
    const uint8_t *p = a;
    while (p < end) {
        struct head h;
        if (!parse_head(&p, end, &h))
            die("a malformed response head", a, n);
        uint8_t *body = NULL;
        size_t blen = 0;
        if (!read_body(&p, end, &h, &body, &blen))
            die("a response body that does not match its framing", a, n);
        /* no-cache: the planning page's files (issue #20) */
        bool ours = h.cache_control != NULL && (header_is(h.cache_control, h.cc_len, "no-store") ||
                                                header_is(h.cache_control, h.cc_len, "no-cache"));
        if (ours && h.status >= 400)
            check_problem(&h, body, blen, a, n);
        else if (!ours && h.status >= 200 && h.status < 400)
            die("a success that did not come from our handlers", a, n);
        if (ours && h.status >= 200 && h.status < 300 && body != NULL && h.content_type != NULL &&
            header_is(h.content_type, h.ct_len, "application/json")) {
            cJSON *doc = cJSON_ParseWithLength((const char *)body, blen);
            bool ok = doc != NULL;
            cJSON_Delete(doc);
            if (!ok)
                die("a JSON body that does not parse", a, n);
        }
        free(body);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (http == NULL)
        start();
    size_t n = 0;
    uint8_t *answer = exchange(data, size, &n);
    if (getenv("FUZZ_HTTP_SHOW") != NULL) /* to see what the corpus exercises */
        fprintf(stderr, "=== %zu bytes in, %zu out\n%.*s\n", size, n, (int)(n > 1500 ? 1500 : n),
                (const char *)answer);
    check_answer(answer, n);
    free(answer);
    return 0;
}
