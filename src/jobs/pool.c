/* src/jobs/pool.c — the worker pool and its supervisor thread (see pool.h).
 *
 * DESIGN: one supervisor thread owns every worker process and both ends of its pipes; no
 * other thread touches them. It loops on poll() over a wake-up pipe (written by
 * myo_pool_wake(), i.e. whenever the job table gains a queued job or a cancel) and each
 * worker's output pipe, with a timeout set by the nearest deadline. In each turn it:
 *   - spawns a worker for every empty slot (fork + exec of the daemon itself in --worker mode,
 *     so the child inherits no thread or lock; a worker that dies before its hello is
 *     restarted with exponential back-off, so a broken binary cannot make a fork storm);
 *   - hands the oldest queued job to each idle worker (one job per process: Ipopt 3.11.9's
 *     sequential MUMPS is not thread-safe) as a 'J' frame with a fresh serial;
 *   - forwards a cancel asked for in the table as a 'C' frame (the worker stops at its next
 *     iteration);
 *   - enforces deadlines with SIGKILL: the job's time limit plus kill_grace_s (the worker's
 *     own deadline should have ended the solve first), kill_grace_s after an ignored cancel,
 *     and the end of the drain grace;
 *   - reads frames: progress and the final result or error go to the job table; end of file
 *     means the process died, and then it is reaped, and the slot is refilled. Its job fails
 *     with the reason in words when we killed it (time limit, ignored cancel, protocol,
 *     shutdown); a worker that died on its own (a crash, the OOM killer, a SIGKILL from
 *     outside) puts its job back at the head of the queue, up to the job table's
 *     max_attempts starts (then it fails with reason attempts_exhausted).
 * Pipes are non-blocking on the daemon's side and the output of a frame is queued per worker,
 * so a stopped or stuck worker can never block the supervisor. Every pipe end is close-on-exec
 * and the child closes everything above fd 3 before the exec, so a worker holds only its own
 * two pipes. Workers get PR_SET_PDEATHSIG (SIGKILL) tied to this thread, which lives as long
 * as the pool, ignore SIGINT/SIGTERM (the daemon drains; Ctrl-C on a terminal must not kill
 * the solves under it) and run in their own process group.
 */
#define _GNU_SOURCE /* pipe2, close_range (Linux) */
#include "pool.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "log/log.h"
#include "myoshare/result.h"
#include "worker.h"

#define READ_CHUNK ((size_t)64 << 10)
#define BACKOFF_MAX_S 5.0
#define STOP_WAIT_S 2.0
/* a worker that has not said hello by then is killed (and restarted with back-off) */
#define HELLO_TIMEOUT_S 30.0

static const char *const restart_names[] = {"crash", "time_limit", "cancel", "protocol",
                                            "shutdown"};

const char *myo_restart_reason_str(enum myo_restart_reason r)
{
    return (unsigned)r < MYO_RESTART_REASONS ? restart_names[r] : "unknown";
}

enum slot_state { SLOT_EMPTY = 0, SLOT_STARTING, SLOT_IDLE, SLOT_BUSY };

enum kill_reason { KILL_NONE = 0, KILL_TIME_LIMIT, KILL_CANCEL, KILL_PROTOCOL, KILL_SHUTDOWN };

struct slot {
    enum slot_state state;
    pid_t pid;
    int to_fd, from_fd;
    struct myo_job *job; /* a reference while busy */
    uint64_t serial;
    double time_limit_s;
    double spawned, started, deadline; /* monotonic s */
    bool cancel_sent;
    double cancel_deadline;
    enum kill_reason killed;
    double respawn_at;
    int failures; /* consecutive deaths before hello */
    unsigned char *rx;
    size_t rx_len, rx_cap;
    unsigned char *tx;
    size_t tx_len, tx_cap;
};

struct myo_pool {
    struct myo_pool_config cfg;
    struct myo_jobs *jobs;
    pthread_t thread;
    bool thread_started;
    int wake_r, wake_w;
    pid_t self;
    pthread_mutex_t lock; /* guards the fields below and stats */
    pthread_cond_t cond;  /* broadcast when busy workers change */
    bool stop;
    bool draining;
    double drain_deadline;
    struct myo_pool_stats stats;
    /* supervisor-only */
    struct slot slots[MYO_POOL_WORKERS_MAX];
};

static double now_s(void)
{
    return myo_log_mono_s();
}

void myo_pool_wake(void *p)
{
    struct myo_pool *pool = p;
    char c = 1;
    /* a full pipe already holds a wake-up: EAGAIN is fine */
    while (write(pool->wake_w, &c, 1) < 0 && errno == EINTR)
        ;
}

/* ---- spawning ---- */

static int set_nonblock(int fd)
{
    int fl = fcntl(fd, F_GETFL);
    return fl < 0 ? -1 : fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

/* Only async-signal-safe calls between fork and exec: the daemon has other threads. */
static void child_exec(struct myo_pool *pool, int in_fd, int out_fd)
{
    sigset_t none;
    sigemptyset(&none);
    struct sigaction ign;
    memset(&ign, 0, sizeof ign);
    ign.sa_handler = SIG_IGN;
    sigemptyset(&ign.sa_mask);
    sigaction(SIGINT, &ign, NULL);
    sigaction(SIGTERM, &ign, NULL);
    sigaction(SIGHUP, &ign, NULL);
    sigprocmask(SIG_SETMASK, &none, NULL);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != pool->self)
        _exit(127);
    setpgid(0, 0);
    /* move both ends above the standard descriptors first: either may be 0..3 */
    int a = fcntl(in_fd, F_DUPFD_CLOEXEC, 10), b = fcntl(out_fd, F_DUPFD_CLOEXEC, 10);
    int devnull = open("/dev/null", O_RDWR | O_CLOEXEC);
    if (a < 0 || b < 0 || devnull < 0 || dup2(a, 0) < 0 || dup2(b, 3) < 0 || dup2(devnull, 1) < 0)
        _exit(127);
    /* nothing else crosses the exec, whatever the daemon inherited without close-on-exec */
    if (close_range(4, ~0U, 0) != 0)
        for (int fd = 4; fd < 4096; fd++)
            close(fd);
    execv(pool->cfg.exe, (char *const *)pool->cfg.worker_argv);
    _exit(127);
}

static void slot_close(struct slot *s)
{
    if (s->to_fd >= 0)
        close(s->to_fd);
    if (s->from_fd >= 0)
        close(s->from_fd);
    s->to_fd = s->from_fd = -1;
    free(s->rx);
    free(s->tx);
    s->rx = s->tx = NULL;
    s->rx_len = s->rx_cap = s->tx_len = s->tx_cap = 0;
}

static void spawn(struct myo_pool *pool, struct slot *s, int index)
{
    int in[2] = {-1, -1}, out[2] = {-1, -1};
    if (pipe2(in, O_CLOEXEC) < 0 || pipe2(out, O_CLOEXEC) < 0) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_ERROR, "cannot create a worker pipe");
        myo_log_str(&l, "error", strerror(errno));
        myo_log_end(&l);
        goto fail;
    }
    pid_t pid = fork();
    if (pid < 0) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_ERROR, "cannot fork a worker");
        myo_log_str(&l, "error", strerror(errno));
        myo_log_end(&l);
        goto fail;
    }
    if (pid == 0)
        child_exec(pool, in[0], out[1]);
    close(in[0]);
    close(out[1]);
    set_nonblock(in[1]);
    set_nonblock(out[0]);
    s->pid = pid;
    s->to_fd = in[1];
    s->from_fd = out[0];
    s->state = SLOT_STARTING;
    s->spawned = now_s();
    s->killed = KILL_NONE;
    s->job = NULL;
    pthread_mutex_lock(&pool->lock);
    pool->stats.alive++;
    pool->stats.spawned_total++;
    pthread_mutex_unlock(&pool->lock);
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_DEBUG, "worker started");
    myo_log_int(&l, "worker", index);
    myo_log_int(&l, "worker_pid", pid);
    myo_log_end(&l);
    return;
fail:
    for (int i = 0; i < 2; i++) {
        if (in[i] >= 0)
            close(in[i]);
        if (out[i] >= 0)
            close(out[i]);
    }
    s->failures++;
    s->respawn_at = now_s() + fmin(BACKOFF_MAX_S, 0.1 * pow(2, s->failures));
}

/* ---- output ---- */

static bool tx_push(struct slot *s, int type, const unsigned char *a, size_t alen,
                    const unsigned char *b, size_t blen)
{
    size_t need = s->tx_len + MYO_FRAME_HEADER + alen + blen;
    if (need > s->tx_cap) {
        size_t cap = s->tx_cap == 0 ? 4096 : s->tx_cap;
        while (cap < need)
            cap *= 2;
        unsigned char *t = realloc(s->tx, cap);
        if (t == NULL)
            return false;
        s->tx = t;
        s->tx_cap = cap;
    }
    myo_frame_header(s->tx + s->tx_len, type, alen + blen);
    s->tx_len += MYO_FRAME_HEADER;
    memcpy(s->tx + s->tx_len, a, alen);
    s->tx_len += alen;
    if (blen > 0)
        memcpy(s->tx + s->tx_len, b, blen);
    s->tx_len += blen;
    return true;
}

/* Writes what the pipe takes; false when the pipe is broken. */
static bool tx_flush(struct slot *s)
{
    size_t off = 0;
    while (off < s->tx_len) {
        ssize_t w = write(s->to_fd, s->tx + off, s->tx_len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            break;
        if (w <= 0)
            return false;
        off += (size_t)w;
    }
    memmove(s->tx, s->tx + off, s->tx_len - off);
    s->tx_len -= off;
    return true;
}

static void kill_worker(struct slot *s, enum kill_reason why)
{
    if (s->pid > 0 && s->killed == KILL_NONE) {
        s->killed = why;
        kill(s->pid, SIGKILL);
    }
}

/* ---- job hand-off and results ---- */

static void set_busy_stats(struct myo_pool *pool, int delta)
{
    pthread_mutex_lock(&pool->lock);
    pool->stats.busy += delta;
    pthread_cond_broadcast(&pool->cond);
    pthread_mutex_unlock(&pool->lock);
}

static void dispatch(struct myo_pool *pool, struct slot *s, int index)
{
    struct myo_blob *request = NULL;
    double limit = 0;
    uint64_t serial = 0;
    struct myo_job *job = myo_jobs_take(pool->jobs, &request, &limit, &serial);
    if (job == NULL)
        return;
    unsigned char ser[8];
    myo_put_u64(ser, serial);
    bool ok = request != NULL &&
              tx_push(s, MYO_FRAME_JOB, ser, 8, (const unsigned char *)request->text, request->len);
    myo_blob_unref(request);
    s->state = SLOT_BUSY;
    s->job = job;
    s->serial = serial;
    s->time_limit_s = limit;
    s->started = now_s();
    s->deadline = s->started + limit + pool->cfg.kill_grace_s;
    s->cancel_sent = false;
    set_busy_stats(pool, +1);
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_INFO, "job started");
    myo_log_str(&l, "job", myo_job_id(job));
    myo_log_int(&l, "worker", index);
    myo_log_int(&l, "worker_pid", s->pid);
    myo_log_num(&l, "time_limit_s", limit);
    myo_log_end(&l);
    if (!ok || !tx_flush(s))
        kill_worker(s, KILL_PROTOCOL);
}

/* Ends the slot's job (the reference goes) and marks the slot idle. */
static void end_job(struct myo_pool *pool, struct slot *s, enum myo_job_status st,
                    enum myo_job_reason reason, const char *message, const char *result,
                    size_t result_len)
{
    if (s->job == NULL)
        return;
    myo_jobs_finish(pool->jobs, s->job, st, reason, message, result, result_len);
    struct myo_log_line l;
    myo_log_begin(&l, st == MYO_JOB_SUCCEEDED ? MYO_LOG_INFO : MYO_LOG_WARN, "job finished");
    myo_log_str(&l, "job", myo_job_id(s->job));
    myo_log_str(&l, "status", myo_job_status_str(st));
    if (st == MYO_JOB_FAILED) {
        myo_log_str(&l, "reason", myo_job_reason_str(reason));
        myo_log_str(&l, "error", message);
    }
    myo_log_num(&l, "duration_ms", (now_s() - s->started) * 1e3);
    myo_log_int(&l, "worker_pid", s->pid);
    myo_log_end(&l);
    myo_jobs_unref(pool->jobs, s->job);
    s->job = NULL;
    s->state = SLOT_IDLE;
    set_busy_stats(pool, -1);
    myo_jobs_save(pool->jobs); /* the commit, once the worker counts as idle */
}

/* Drops the slot's job without finishing it (the reference goes) and marks the slot idle. */
static void drop_job(struct myo_pool *pool, struct slot *s)
{
    myo_jobs_unref(pool->jobs, s->job);
    s->job = NULL;
    s->state = SLOT_IDLE;
    set_busy_stats(pool, -1);
}

/* The daemon stops under a running job: left queued in the store for the next start, or,
 * without a store, failed (reason shutdown). */
static void stop_job(struct myo_pool *pool, struct slot *s, const char *message)
{
    if (s->job == NULL)
        return;
    if (!myo_jobs_suspend(pool->jobs, s->job)) {
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_SHUTDOWN, message, NULL, 0);
        return;
    }
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_WARN, "job left for the next start");
    myo_log_str(&l, "job", myo_job_id(s->job));
    myo_log_str(&l, "error", message);
    myo_log_end(&l);
    drop_job(pool, s);
}

static void on_result(struct myo_pool *pool, struct slot *s, const unsigned char *p, size_t n)
{
    if (n < 1)
        return;
    enum myo_outcome outcome = (enum myo_outcome)p[0];
    const char *json = (const char *)p + 1;
    size_t len = n - 1;
    char msg[160];
    switch (outcome) {
    case MYO_OUTCOME_CANCELLED:
        end_job(pool, s, MYO_JOB_CANCELLED, MYO_REASON_NONE, "cancelled", json, len);
        break;
    case MYO_OUTCOME_TIME_LIMIT:
        snprintf(msg, sizeof msg, "the solve reached its time limit of %g s", s->time_limit_s);
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_TIME_LIMIT, msg, json, len);
        break;
    case MYO_OUTCOME_ERROR:
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_SOLVER_ERROR,
                "the optimizer failed (see result.solver.message)", json, len);
        break;
    default:
        end_job(pool, s, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, json, len);
        break;
    }
}

/* Handles one frame from a worker; false for a protocol violation. */
static bool on_frame(struct myo_pool *pool, struct slot *s, const struct myo_frame *f)
{
    switch (f->type) {
    case MYO_FRAME_HELLO:
        if (s->state != SLOT_STARTING)
            return false;
        s->state = SLOT_IDLE;
        s->failures = 0;
        pthread_mutex_lock(&pool->lock);
        pool->stats.ready++;
        pthread_mutex_unlock(&pool->lock);
        return true;
    case MYO_FRAME_PROGRESS:
        if (s->state != SLOT_BUSY)
            return false;
        myo_jobs_progress(pool->jobs, s->job, (const char *)f->payload, f->len);
        return true;
    case MYO_FRAME_RESULT:
        if (s->state != SLOT_BUSY)
            return false;
        on_result(pool, s, f->payload, f->len);
        return true;
    case MYO_FRAME_ERROR: {
        if (s->state != SLOT_BUSY)
            return false;
        char msg[256];
        snprintf(msg, sizeof msg, "%.*s", (int)(f->len < 255 ? f->len : 255),
                 (const char *)f->payload);
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_SOLVER_ERROR, msg, NULL, 0);
        return true;
    }
    default:
        return false;
    }
}

/* The process behind the slot is gone (its pipe reached end of file): reap it, fail its job
 * with the reason, and schedule the slot's refill. */
static void reap(struct myo_pool *pool, struct slot *s, int index)
{
    int status = 0;
    pid_t r;
    do {
        r = waitpid(s->pid, &status, 0);
    } while (r < 0 && errno == EINTR);
    char how[96];
    if (r < 0)
        snprintf(how, sizeof how, "the worker process vanished");
    else if (WIFSIGNALED(status))
        snprintf(how, sizeof how, "the worker process was killed by signal %d (%s)",
                 WTERMSIG(status), strsignal(WTERMSIG(status)));
    else
        snprintf(how, sizeof how, "the worker process exited with status %d", WEXITSTATUS(status));
    bool was_ready = s->state == SLOT_IDLE || s->state == SLOT_BUSY;
    enum myo_restart_reason rr = s->killed == KILL_TIME_LIMIT ? MYO_RESTART_TIME_LIMIT
                                 : s->killed == KILL_CANCEL   ? MYO_RESTART_CANCEL
                                 : s->killed == KILL_PROTOCOL ? MYO_RESTART_PROTOCOL
                                 : s->killed == KILL_SHUTDOWN ? MYO_RESTART_SHUTDOWN
                                                              : MYO_RESTART_CRASH;
    /* the pool's counters first: whoever sees the job end sees the worker gone */
    pthread_mutex_lock(&pool->lock);
    pool->stats.alive--;
    if (was_ready)
        pool->stats.ready--;
    if (!pool->stop)
        pool->stats.restarts_total[rr]++;
    pthread_mutex_unlock(&pool->lock);
    char msg[256];
    switch (s->killed) {
    case KILL_TIME_LIMIT:
        snprintf(msg, sizeof msg,
                 "time limit exceeded: the solve overran its time limit of %g s by %g s and its "
                 "worker was killed",
                 s->time_limit_s, pool->cfg.kill_grace_s);
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_TIME_LIMIT, msg, NULL, 0);
        break;
    case KILL_CANCEL:
        snprintf(msg, sizeof msg, "cancelled: the worker did not stop within %g s and was killed",
                 pool->cfg.kill_grace_s);
        end_job(pool, s, MYO_JOB_CANCELLED, MYO_REASON_NONE, msg, NULL, 0);
        break;
    case KILL_PROTOCOL:
        end_job(pool, s, MYO_JOB_FAILED, MYO_REASON_INTERNAL,
                "the worker broke the pipe protocol and was killed", NULL, 0);
        break;
    case KILL_SHUTDOWN:
        stop_job(pool, s, "the daemon shut down: the job did not finish within the grace period");
        break;
    case KILL_NONE:
        if (s->job != NULL && myo_jobs_cancel_requested(pool->jobs, s->job) && s->cancel_sent) {
            snprintf(msg, sizeof msg, "cancelled: %s", how);
            end_job(pool, s, MYO_JOB_CANCELLED, MYO_REASON_NONE, msg, NULL, 0);
        } else if (s->job != NULL) {
            /* not the job's fault as far as we know: run it again, a bounded number of times */
            snprintf(msg, sizeof msg, "%s during the solve", how);
            bool again = myo_jobs_retry(pool->jobs, s->job, msg);
            struct myo_log_line l;
            myo_log_begin(&l, MYO_LOG_WARN,
                          again ? "job re-queued" : "job failed: attempts exhausted");
            myo_log_str(&l, "job", myo_job_id(s->job));
            myo_log_str(&l, "error", msg);
            myo_log_end(&l);
            drop_job(pool, s);
        }
        break;
    }
    if (s->state == SLOT_IDLE)
        s->state = SLOT_EMPTY; /* end_job marked it idle */
    struct myo_log_line l;
    myo_log_begin(&l, pool->stop ? MYO_LOG_DEBUG : MYO_LOG_WARN, "worker exited");
    myo_log_int(&l, "worker", index);
    myo_log_int(&l, "worker_pid", s->pid);
    myo_log_str(&l, "reason", how);
    myo_log_str(&l, "restart", myo_restart_reason_str(rr));
    myo_log_end(&l);
    slot_close(s);
    s->pid = 0;
    s->state = SLOT_EMPTY;
    if (!was_ready)
        s->failures++;
    s->respawn_at =
        s->failures > 0 ? now_s() + fmin(BACKOFF_MAX_S, 0.1 * pow(2, s->failures)) : now_s();
}

/* Reads everything the worker wrote; handles complete frames. */
static void on_readable(struct myo_pool *pool, struct slot *s, int index)
{
    for (;;) {
        if (s->rx_cap - s->rx_len < READ_CHUNK) {
            size_t cap = s->rx_cap == 0 ? READ_CHUNK * 2 : s->rx_cap * 2;
            unsigned char *b = cap <= MYO_FRAME_MAX * 2 ? realloc(s->rx, cap) : NULL;
            if (b == NULL) {
                kill_worker(s, KILL_PROTOCOL);
                return;
            }
            s->rx = b;
            s->rx_cap = cap;
        }
        ssize_t r = read(s->from_fd, s->rx + s->rx_len, s->rx_cap - s->rx_len);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            break;
        if (r <= 0) {
            reap(pool, s, index);
            return;
        }
        s->rx_len += (size_t)r;
        size_t off = 0;
        for (;;) {
            struct myo_frame f;
            long used = myo_frame_parse(s->rx + off, s->rx_len - off, &f);
            if (used == 0)
                break;
            if (used < 0 || !on_frame(pool, s, &f)) {
                kill_worker(s, KILL_PROTOCOL);
                s->rx_len = 0;
                return;
            }
            off += (size_t)used;
        }
        memmove(s->rx, s->rx + off, s->rx_len - off);
        s->rx_len -= off;
        if (s->rx_len == 0 && s->rx_cap > READ_CHUNK * 2) {
            /* a result frame grew the buffer (tens of MB): give it back, not keep it for the
             * next job (issue #18) */
            free(s->rx);
            s->rx = NULL;
            s->rx_cap = 0;
        }
    }
}

/* ---- the supervisor ---- */

static void *supervise(void *arg)
{
    struct myo_pool *pool = arg;
    int n = pool->cfg.workers;
    struct pollfd pfd[1 + 2 * MYO_POOL_WORKERS_MAX];
    int who[1 + 2 * MYO_POOL_WORKERS_MAX];
    for (;;) {
        pthread_mutex_lock(&pool->lock);
        bool stop = pool->stop, draining = pool->draining;
        double drain_deadline = pool->drain_deadline;
        pthread_mutex_unlock(&pool->lock);
        if (stop)
            break;
        double now = now_s(), next = now + 1.0;
        for (int i = 0; i < n; i++) {
            struct slot *s = &pool->slots[i];
            if (s->state == SLOT_EMPTY && !draining) {
                if (now >= s->respawn_at)
                    spawn(pool, s, i);
                else
                    next = fmin(next, s->respawn_at);
            }
            if (s->state == SLOT_STARTING && s->killed == KILL_NONE) {
                if (now >= s->spawned + HELLO_TIMEOUT_S)
                    kill_worker(s, KILL_PROTOCOL);
                else
                    next = fmin(next, s->spawned + HELLO_TIMEOUT_S);
            }
            if (s->state == SLOT_IDLE && !draining)
                dispatch(pool, s, i);
            if (s->state == SLOT_BUSY && s->killed == KILL_NONE) {
                if (!s->cancel_sent && myo_jobs_cancel_requested(pool->jobs, s->job)) {
                    unsigned char ser[8];
                    myo_put_u64(ser, s->serial);
                    s->cancel_sent = true;
                    s->cancel_deadline = now + pool->cfg.kill_grace_s;
                    if (!tx_push(s, MYO_FRAME_CANCEL, ser, 8, NULL, 0) || !tx_flush(s))
                        kill_worker(s, KILL_PROTOCOL);
                }
                if (now >= s->deadline)
                    kill_worker(s, KILL_TIME_LIMIT);
                else if (s->cancel_sent && now >= s->cancel_deadline)
                    kill_worker(s, KILL_CANCEL);
                else if (draining && now >= drain_deadline)
                    kill_worker(s, KILL_SHUTDOWN);
                next = fmin(next, s->deadline);
                if (s->cancel_sent)
                    next = fmin(next, s->cancel_deadline);
                if (draining)
                    next = fmin(next, drain_deadline);
            }
        }
        int np = 0;
        pfd[np] = (struct pollfd){pool->wake_r, POLLIN, 0};
        who[np++] = -1;
        for (int i = 0; i < n; i++) {
            struct slot *s = &pool->slots[i];
            if (s->from_fd >= 0) {
                pfd[np] = (struct pollfd){s->from_fd, POLLIN, 0};
                who[np++] = i;
            }
            if (s->to_fd >= 0 && s->tx_len > 0) {
                pfd[np] = (struct pollfd){s->to_fd, POLLOUT, 0};
                who[np++] = MYO_POOL_WORKERS_MAX + i;
            }
        }
        int timeout_ms = (int)ceil((next - now) * 1e3);
        if (timeout_ms < 0)
            timeout_ms = 0;
        int rc = poll(pfd, (nfds_t)np, timeout_ms);
        if (rc < 0 && errno != EINTR) {
            myo_log(MYO_LOG_ERROR, "supervisor: poll failed");
            continue;
        }
        for (int k = 0; rc > 0 && k < np; k++) {
            if (pfd[k].revents == 0)
                continue;
            if (who[k] == -1) {
                char buf[256];
                while (read(pool->wake_r, buf, sizeof buf) > 0)
                    ;
            } else if (who[k] >= MYO_POOL_WORKERS_MAX) {
                struct slot *s = &pool->slots[who[k] - MYO_POOL_WORKERS_MAX];
                if (s->to_fd >= 0 && !tx_flush(s))
                    kill_worker(s, KILL_PROTOCOL);
            } else {
                struct slot *s = &pool->slots[who[k]];
                if (s->from_fd >= 0)
                    on_readable(pool, s, who[k]);
            }
        }
    }
    return NULL;
}

enum myo_status myo_pool_start(const struct myo_pool_config *cfg, struct myo_jobs *jobs,
                               struct myo_pool **out, struct myo_error *err)
{
    if (cfg->workers < 1 || cfg->workers > MYO_POOL_WORKERS_MAX)
        return myo_error_set(err, MYO_E_INVALID, "", "workers must be 1 to %d",
                             MYO_POOL_WORKERS_MAX);
    struct myo_pool *pool = calloc(1, sizeof *pool);
    if (pool == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    pool->cfg = *cfg;
    pool->jobs = jobs;
    pool->self = getpid();
    pool->stats.configured = cfg->workers;
    for (int i = 0; i < MYO_POOL_WORKERS_MAX; i++)
        pool->slots[i].to_fd = pool->slots[i].from_fd = -1;
    int wp[2];
    if (pipe2(wp, O_CLOEXEC | O_NONBLOCK) < 0) {
        free(pool);
        return myo_error_set(err, MYO_E_INTERNAL, "", "pipe: %s", strerror(errno));
    }
    pool->wake_r = wp[0];
    pool->wake_w = wp[1];
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_mutex_init(&pool->lock, NULL);
    pthread_cond_init(&pool->cond, &ca);
    pthread_condattr_destroy(&ca);
    if (pthread_create(&pool->thread, NULL, supervise, pool) != 0) {
        myo_pool_stop(pool);
        return myo_error_set(err, MYO_E_INTERNAL, "", "cannot start the supervisor thread");
    }
    pool->thread_started = true;
    *out = pool;
    return MYO_OK;
}

void myo_pool_stats(struct myo_pool *pool, struct myo_pool_stats *out)
{
    pthread_mutex_lock(&pool->lock);
    *out = pool->stats;
    pthread_mutex_unlock(&pool->lock);
}

void myo_pool_drain(struct myo_pool *pool, double grace_s)
{
    pthread_mutex_lock(&pool->lock);
    if (!pool->draining) {
        pool->draining = true;
        pool->drain_deadline = now_s() + grace_s;
    } else {
        pool->drain_deadline = fmin(pool->drain_deadline, now_s() + grace_s);
    }
    pthread_mutex_unlock(&pool->lock);
    myo_pool_wake(pool);
    pthread_mutex_lock(&pool->lock);
    while (pool->stats.busy > 0)
        pthread_cond_wait(&pool->cond, &pool->lock);
    pthread_mutex_unlock(&pool->lock);
}

void myo_pool_stop(struct myo_pool *pool)
{
    if (pool == NULL)
        return;
    if (pool->thread_started) {
        pthread_mutex_lock(&pool->lock);
        pool->stop = true;
        pthread_mutex_unlock(&pool->lock);
        myo_pool_wake(pool);
        pthread_join(pool->thread, NULL);
    }
    /* the supervisor is gone: its slots are ours now. Closing a worker's input makes it exit;
     * one that does not within STOP_WAIT_S is killed. */
    int n = pool->cfg.workers;
    for (int i = 0; i < n; i++) {
        struct slot *s = &pool->slots[i];
        if (s->to_fd >= 0) {
            close(s->to_fd);
            s->to_fd = -1;
        }
    }
    double until = now_s() + STOP_WAIT_S;
    for (int i = 0; i < n; i++) {
        struct slot *s = &pool->slots[i];
        if (s->pid <= 0)
            continue;
        int status;
        while (waitpid(s->pid, &status, WNOHANG) == 0) {
            if (now_s() >= until) {
                kill(s->pid, SIGKILL);
                waitpid(s->pid, &status, 0);
                break;
            }
            usleep(10000);
        }
        if (s->job != NULL)
            stop_job(pool, s, "the daemon shut down before the job finished");
        slot_close(s);
        s->pid = 0;
    }
    close(pool->wake_r);
    close(pool->wake_w);
    pthread_mutex_destroy(&pool->lock);
    pthread_cond_destroy(&pool->cond);
    free(pool);
}
