/* src/jobs/worker.c — the worker process: one solve at a time, driven over two pipes.
 *
 * DESIGN: myoshared re-executes itself with --worker for every pool slot (pool.c), so a worker
 * starts with a fresh address space: no libmicrohttpd thread, no lock and no job table is
 * inherited. It owns exactly one job at a time and runs the same calls as `myoshare solve`:
 * myo_codec_decode_request, myo_solve with a progress hook, myo_codec_encode_result. Ipopt's
 * sequential MUMPS is not thread-safe, so one process never runs two solves.
 * The progress hook is where the worker listens while it solves: it sends one 'P' frame per
 * iteration and polls its input without blocking; a 'C' frame for the current job, or the
 * input closing (the daemon is gone), makes the hook return non-zero, and myo_solve ends with
 * outcome cancelled at that iteration. The solve's own deadline (solver.time_limit_s, already
 * capped by the daemon) is the library's; the daemon SIGKILLs a worker that overruns it.
 * A write that fails (the daemon is gone) ends the process. Never writes to stdout: the daemon
 * points fd 1 at /dev/null so that nothing a library prints can corrupt a frame.
 * Reproducibility: a worker solves many jobs in one process, unlike `myoshare solve`; the
 * library resets SCOTCH's random generator before every Ipopt solve (src/optimize/nlp.c), and with
 * SCOTCH_PTHREAD_NUMBER=1 (set by main) every job gives the result of `myoshare solve` on the
 * same request, bit for bit.
 */
#include "worker.h"

#include <errno.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "log/log.h"
#include "myoshare/codec.h"
#include "myoshare/solve.h"

long myo_frame_parse(const unsigned char *buf, size_t len, struct myo_frame *frame)
{
    if (len < 4)
        return 0;
    uint32_t n =
        (uint32_t)buf[0] << 24 | (uint32_t)buf[1] << 16 | (uint32_t)buf[2] << 8 | (uint32_t)buf[3];
    if (n == 0 || n > MYO_FRAME_MAX)
        return -1;
    if (len < 5)
        return 0;
    switch (buf[4]) {
    case MYO_FRAME_JOB:
    case MYO_FRAME_CANCEL:
    case MYO_FRAME_HELLO:
    case MYO_FRAME_PROGRESS:
    case MYO_FRAME_RESULT:
    case MYO_FRAME_ERROR:
        break;
    default:
        return -1;
    }
    if (len - 4 < n)
        return 0;
    frame->type = buf[4];
    frame->payload = buf + 5;
    frame->len = n - 1;
    return (long)(4 + (size_t)n);
}

void myo_frame_header(unsigned char h[MYO_FRAME_HEADER], int type, size_t payload_len)
{
    uint32_t n = (uint32_t)(payload_len + 1);
    h[0] = (unsigned char)(n >> 24);
    h[1] = (unsigned char)(n >> 16);
    h[2] = (unsigned char)(n >> 8);
    h[3] = (unsigned char)n;
    h[4] = (unsigned char)type;
}

void myo_put_u64(unsigned char out[8], uint64_t v)
{
    for (int i = 0; i < 8; i++)
        out[i] = (unsigned char)(v >> (56 - 8 * i));
}

uint64_t myo_get_u64(const unsigned char in[8])
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v = v << 8 | in[i];
    return v;
}

struct worker {
    int in_fd, out_fd;
    uint64_t serial;  /* the job being solved */
    bool cancelled;   /* a 'C' frame for it arrived */
    bool parent_gone; /* input closed or broken */
    bool write_failed;
};

/* Reads exactly n bytes; 1 done, 0 end of file before the first byte, -1 error or a short
 * read. */
static int read_full(int fd, unsigned char *buf, size_t n)
{
    size_t off = 0;
    while (off < n) {
        ssize_t r = read(fd, buf + off, n - off);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return -1;
        if (r == 0)
            return off == 0 ? 0 : -1;
        off += (size_t)r;
    }
    return 1;
}

static bool write_full(int fd, const void *buf, size_t n)
{
    const unsigned char *p = buf;
    while (n > 0) {
        ssize_t w = write(fd, p, n);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return false;
        p += w;
        n -= (size_t)w;
    }
    return true;
}

/* One frame: header, optional 1-byte prefix, payload. */
static void send_frame(struct worker *w, int type, const unsigned char *prefix, size_t plen,
                       const char *payload, size_t len)
{
    if (w->write_failed)
        return;
    unsigned char h[MYO_FRAME_HEADER];
    myo_frame_header(h, type, plen + len);
    if (!write_full(w->out_fd, h, sizeof h) || (plen > 0 && !write_full(w->out_fd, prefix, plen)) ||
        (len > 0 && !write_full(w->out_fd, payload, len)))
        w->write_failed = true;
}

/* Reads one frame (blocking) into a heap buffer. 1 ok, 0 end of file, -1 error. */
static int read_frame(int fd, int *type, unsigned char **payload, size_t *len)
{
    unsigned char h[MYO_FRAME_HEADER];
    int rc = read_full(fd, h, sizeof h);
    if (rc <= 0)
        return rc;
    struct myo_frame f;
    uint32_t n = (uint32_t)h[0] << 24 | (uint32_t)h[1] << 16 | (uint32_t)h[2] << 8 | h[3];
    if (myo_frame_parse(h, sizeof h, &f) < 0 || n == 0)
        return -1;
    size_t plen = n - 1;
    unsigned char *p = malloc(plen + 1);
    if (p == NULL)
        return -1;
    if (plen > 0 && read_full(fd, p, plen) != 1) {
        free(p);
        return -1;
    }
    p[plen] = '\0';
    *type = h[4];
    *payload = p;
    *len = plen;
    return 1;
}

/* Takes in any frame waiting on the input without blocking: a cancel for the current job
 * sets the flag, a closed input means the daemon is gone. */
static void poll_input(struct worker *w)
{
    while (!w->parent_gone) {
        struct pollfd p = {w->in_fd, POLLIN, 0};
        int rc = poll(&p, 1, 0);
        if (rc < 0 && errno == EINTR)
            continue;
        if (rc <= 0)
            return;
        if (p.revents & (POLLERR | POLLNVAL)) {
            w->parent_gone = true;
            return;
        }
        int type;
        unsigned char *payload;
        size_t len;
        rc = read_frame(w->in_fd, &type, &payload, &len);
        if (rc <= 0) {
            w->parent_gone = true;
            return;
        }
        if (type == MYO_FRAME_CANCEL && len == 8 && myo_get_u64(payload) == w->serial)
            w->cancelled = true;
        free(payload);
    }
}

static int on_progress(const struct myo_progress *progress, void *user)
{
    struct worker *w = user;
    char *line = myo_codec_encode_progress(progress, NULL);
    /* a non-finite iterate cannot be encoded: skip that record rather than lie */
    if (line != NULL) {
        send_frame(w, MYO_FRAME_PROGRESS, NULL, 0, line, strlen(line));
        free(line);
    }
    poll_input(w);
    return w->cancelled || w->parent_gone || w->write_failed ? 1 : 0;
}

static void send_error(struct worker *w, const char *what, const struct myo_error *err)
{
    char msg[MYO_ERROR_MESSAGE_MAX + MYO_ERROR_POINTER_MAX + 64];
    if (err != NULL && err->pointer[0] != '\0')
        snprintf(msg, sizeof msg, "%s: %s at %s: %s", what, myo_status_str(err->code), err->pointer,
                 err->message);
    else if (err != NULL)
        snprintf(msg, sizeof msg, "%s: %s: %s", what, myo_status_str(err->code), err->message);
    else
        snprintf(msg, sizeof msg, "%s", what);
    send_frame(w, MYO_FRAME_ERROR, NULL, 0, msg, strlen(msg));
}

static void run_job(struct worker *w, const unsigned char *payload, size_t len)
{
    static struct myo_problem problem; /* ~10 kB: off the stack */
    struct myo_error_list errors;
    struct myo_error err;
    myo_error_clear(&err);
    w->serial = myo_get_u64(payload);
    w->cancelled = false;
    /* the daemon applied its limits (--max-intervals, --max-output-values ...) when it took the
     * request: the worker takes whatever the library can */
    struct myo_limits ceiling;
    myo_limits_ceiling(&ceiling);
    enum myo_status st =
        myo_codec_decode_request((const char *)payload + 8, len - 8, &ceiling, &problem, &errors);
    if (st != MYO_OK) {
        send_error(w, "the worker cannot decode the request",
                   errors.count > 0 ? &errors.items[0] : NULL);
        return;
    }
    struct myo_solve_hooks hooks = {on_progress, w};
    struct myo_result result;
    myo_result_init(&result);
    st = myo_solve(&problem, &hooks, &result, &err);
    if (st != MYO_OK) {
        myo_result_deinit(&result);
        send_error(w, "the solve failed", &err);
        return;
    }
    char *json = myo_codec_encode_result(&result, &err);
    unsigned char outcome = (unsigned char)result.solver.status;
    myo_result_deinit(&result);
    if (json == NULL) {
        send_error(w, "the result cannot be encoded", &err);
        return;
    }
    send_frame(w, MYO_FRAME_RESULT, &outcome, 1, json, strlen(json));
    free(json);
}

int myo_worker_main(int in_fd, int out_fd)
{
    struct worker w = {in_fd, out_fd, 0, false, false, false};
    /* MUMPS's workspace stays in the heap during a solve; given back after each job, so an
     * idle worker does not hold its last job's peak (myoshare/solve.h) */
    myo_host_tune_allocator();
    send_frame(&w, MYO_FRAME_HELLO, NULL, 0, NULL, 0);
    int status = 0;
    while (!w.write_failed && !w.parent_gone) {
        int type;
        unsigned char *payload;
        size_t len;
        int rc = read_frame(in_fd, &type, &payload, &len);
        if (rc == 0)
            break;
        if (rc < 0) {
            myo_log(MYO_LOG_ERROR, "worker: broken input pipe");
            status = 1;
            break;
        }
        if (type == MYO_FRAME_JOB && len >= 8) {
            run_job(&w, payload, len);
            myo_host_release_memory();
        } else if (type != MYO_FRAME_CANCEL) {
            myo_log(MYO_LOG_ERROR, "worker: unexpected frame");
            free(payload);
            status = 1;
            break;
        }
        free(payload);
    }
    if (w.write_failed)
        status = 1;
    return status;
}
