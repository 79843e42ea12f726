/* src/service/jobs.c — the job table (see jobs.h).
 *
 * DESIGN: one mutex guards the whole table: a hash of jobs by id, the FIFO queue of queued
 * jobs, the FIFO of finished jobs (the oldest is forgotten once more than max_finished are
 * kept), every job's state and event log, and the counters behind /metrics. Each job has its
 * own condition variable (on CLOCK_MONOTONIC), broadcast whenever an event is appended, on
 * which the streams of that job wait. HTTP threads call submit/find/cancel/view/next_event;
 * the pool's supervisor thread calls take/progress/finish. Nothing here blocks while holding
 * the lock, does I/O, or calls back into the caller with the lock held (the pool is notified
 * after unlocking).
 * Event log: append-only, sequence numbers from 1, each event a reference-counted immutable
 * JSON blob, so a stream copies an event out without holding the lock (a result event can be
 * megabytes). Iteration events are bounded per job by max_events: when the cap is reached,
 * every other iteration event is dropped and only every stride-th iteration is logged from
 * then on (stride doubles), so the log always spans the whole solve; the queued, started and
 * final events are never dropped. Sequence numbers are never reused: a reader resuming after
 * a dropped event simply continues with the next kept one.
 * References: the table holds one reference to each job it lists; a job leaves the table when
 * it is forgotten and is freed when its last reference goes.
 */
#include "jobs.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "myoshare/codec.h"

#define HASH_BUCKETS 4096
#define RECENT_SOLVES 64

const double myo_solve_bucket_le[MYO_SOLVE_BUCKETS] = {0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1,
                                                       2.5,  5,     10,   30,  60,   120, 600};

static const char *const status_names[] = {"queued", "running", "succeeded", "failed", "cancelled"};
static const char *const reason_names[] = {"none",           "time_limit", "solver_error",
                                           "worker_crashed", "shutdown",   "internal"};
static const char *const event_names[] = {"queued", "started", "iteration",
                                          "result", "failed",  "cancelled"};

const char *myo_job_status_str(enum myo_job_status s)
{
    return (unsigned)s < MYO_JOB_STATUS_COUNT ? status_names[s] : "unknown";
}

const char *myo_job_reason_str(enum myo_job_reason r)
{
    return (unsigned)r <= MYO_REASON_INTERNAL ? reason_names[r] : "unknown";
}

const char *myo_event_type_str(enum myo_event_type t)
{
    return (unsigned)t <= MYO_EVENT_CANCELLED ? event_names[t] : "unknown";
}

struct myo_blob *myo_blob_new(const char *text, size_t len)
{
    struct myo_blob *b = malloc(sizeof *b + len + 1);
    if (b == NULL)
        return NULL;
    atomic_init(&b->refs, 1);
    b->len = len;
    if (len > 0)
        memcpy(b->text, text, len);
    b->text[len] = '\0';
    return b;
}

struct myo_blob *myo_blob_ref(struct myo_blob *b)
{
    if (b != NULL)
        atomic_fetch_add_explicit(&b->refs, 1, memory_order_relaxed);
    return b;
}

void myo_blob_unref(struct myo_blob *b)
{
    if (b != NULL && atomic_fetch_sub_explicit(&b->refs, 1, memory_order_acq_rel) == 1)
        free(b);
}

struct slot {
    uint64_t seq;
    enum myo_event_type type;
    long iteration; /* index of the progress record, -1 for other events */
    struct myo_blob *json;
};

struct myo_job {
    char id[MYO_JOB_ID_LEN + 1];
    char owner[MYO_JOB_OWNER_MAX + 1]; /* access control: who submitted it */
    int refs;
    bool in_table;
    enum myo_job_status status;
    enum myo_job_reason reason;
    char message[256];
    double created_at, started_at, finished_at, started_mono;
    double time_limit_s;
    bool cancel_requested;
    struct myo_blob *request, *progress, *result;
    long iterations; /* progress records received */
    long stride;     /* log every stride-th iteration */
    int iteration_events;
    struct slot *log;
    int n_log, cap_log;
    uint64_t next_seq;
    pthread_cond_t cond;
    struct myo_job *hash_next, *queue_next, *done_next;
};

struct myo_jobs {
    pthread_mutex_t lock;
    struct myo_jobs_config cfg;
    struct myo_job *buckets[HASH_BUCKETS];
    struct myo_job *queue_head, *queue_tail;
    int queue_len;
    struct myo_job *done_head, *done_tail;
    int done_len;
    bool draining, stopping;
    void (*notify)(void *);
    void *notify_user;
    uint64_t next_serial;
    struct myo_jobs_stats st; /* counters; queue fields filled on read */
    double recent[RECENT_SOLVES];
    int recent_n, recent_i;
};

static bool is_final(enum myo_job_status s)
{
    return s == MYO_JOB_SUCCEEDED || s == MYO_JOB_FAILED || s == MYO_JOB_CANCELLED;
}

static unsigned hash_id(const char *id)
{
    unsigned h = 2166136261u; /* FNV-1a */
    for (const char *p = id; *p != '\0'; p++)
        h = (h ^ (unsigned char)*p) * 16777619u;
    return h % HASH_BUCKETS;
}

bool myo_job_id_valid(const char *s)
{
    size_t n = 0;
    for (; s[n] != '\0'; n++) {
        char c = s[n];
        if (n >= MYO_JOB_ID_LEN || !((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')))
            return false;
    }
    return n == MYO_JOB_ID_LEN;
}

static bool random_bytes(unsigned char *buf, size_t n)
{
    size_t off = 0;
    while (off < n) {
        ssize_t r = getrandom(buf + off, n - off, 0);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return false;
        off += (size_t)r;
    }
    return true;
}

static void new_id(char out[MYO_JOB_ID_LEN + 1], uint64_t fallback)
{
    unsigned char raw[MYO_JOB_ID_LEN / 2];
    if (!random_bytes(raw, sizeof raw)) {
        /* no entropy source: still unique within this process, just guessable */
        uint64_t t = (uint64_t)(myo_log_wall_s() * 1e6);
        for (size_t i = 0; i < sizeof raw; i++)
            raw[i] = (unsigned char)((i < 8 ? t >> (8 * i) : fallback >> (8 * (i - 8))) & 0xff);
    }
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < sizeof raw; i++) {
        out[2 * i] = hex[raw[i] >> 4];
        out[2 * i + 1] = hex[raw[i] & 15];
    }
    out[MYO_JOB_ID_LEN] = '\0';
}

enum myo_status myo_jobs_new(const struct myo_jobs_config *cfg, struct myo_jobs **out)
{
    struct myo_jobs *j = calloc(1, sizeof *j);
    if (j == NULL)
        return MYO_E_NOMEM;
    j->cfg = *cfg;
    if (j->cfg.max_events < 16)
        j->cfg.max_events = 16;
    if (pthread_mutex_init(&j->lock, NULL) != 0) {
        free(j);
        return MYO_E_INTERNAL;
    }
    *out = j;
    return MYO_OK;
}

static void job_free(struct myo_job *job)
{
    for (int i = 0; i < job->n_log; i++)
        myo_blob_unref(job->log[i].json);
    free(job->log);
    myo_blob_unref(job->request);
    myo_blob_unref(job->progress);
    myo_blob_unref(job->result);
    pthread_cond_destroy(&job->cond);
    free(job);
}

/* Drops a reference; the lock is held. */
static void unref_locked(struct myo_job *job)
{
    if (--job->refs == 0)
        job_free(job);
}

void myo_jobs_free(struct myo_jobs *jobs)
{
    if (jobs == NULL)
        return;
    for (int b = 0; b < HASH_BUCKETS; b++) {
        struct myo_job *job = jobs->buckets[b];
        while (job != NULL) {
            struct myo_job *next = job->hash_next;
            job->in_table = false;
            unref_locked(job);
            job = next;
        }
    }
    pthread_mutex_destroy(&jobs->lock);
    free(jobs);
}

void myo_jobs_set_notify(struct myo_jobs *jobs, void (*fn)(void *), void *user)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->notify = fn;
    jobs->notify_user = user;
    pthread_mutex_unlock(&jobs->lock);
}

static void notify(struct myo_jobs *jobs)
{
    void (*fn)(void *);
    void *user;
    pthread_mutex_lock(&jobs->lock);
    fn = jobs->notify;
    user = jobs->notify_user;
    pthread_mutex_unlock(&jobs->lock);
    if (fn != NULL)
        fn(user);
}

/* ---- the event log (lock held) ---- */

/* Removes every other iteration event (the 2nd, 4th, ...) and doubles the stride. */
static void thin_log(struct myo_job *job)
{
    int w = 0, seen = 0;
    for (int r = 0; r < job->n_log; r++) {
        struct slot s = job->log[r];
        if (s.type == MYO_EVENT_ITERATION && seen++ % 2 == 1) {
            myo_blob_unref(s.json);
            job->iteration_events--;
            continue;
        }
        job->log[w++] = s;
    }
    job->n_log = w;
    job->stride *= 2;
}

/* Appends an event whose JSON is text (taken: freed here). Returns false when out of memory
 * (the event is lost; the job state is still updated by the caller). */
static bool append(struct myo_job *job, enum myo_event_type type, long iteration, char *text,
                   size_t len, uint64_t seq)
{
    struct myo_blob *b = text != NULL ? myo_blob_new(text, len) : NULL;
    free(text);
    if (b == NULL)
        return false;
    if (job->n_log == job->cap_log) {
        int cap = job->cap_log == 0 ? 16 : job->cap_log * 2;
        struct slot *s = realloc(job->log, (size_t)cap * sizeof *s);
        if (s == NULL) {
            myo_blob_unref(b);
            return false;
        }
        job->log = s;
        job->cap_log = cap;
    }
    job->log[job->n_log++] = (struct slot){seq, type, iteration, b};
    if (type == MYO_EVENT_ITERATION)
        job->iteration_events++;
    pthread_cond_broadcast(&job->cond);
    return true;
}

/* printf into a new heap string; NULL when out of memory. */
static char *format(size_t *len, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static char *format(size_t *len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0)
        return NULL;
    char *s = malloc((size_t)n + 1);
    if (s == NULL)
        return NULL;
    va_start(ap, fmt);
    vsnprintf(s, (size_t)n + 1, fmt, ap);
    va_end(ap);
    *len = (size_t)n;
    return s;
}

/* An event with only seq, type, job and ts. */
static void append_simple(struct myo_job *job, enum myo_event_type type, double t)
{
    char ts[32];
    myo_log_format_time(t, ts, sizeof ts);
    uint64_t seq = job->next_seq++;
    size_t len = 0;
    char *text = format(&len, "{\"seq\":%llu,\"type\":\"%s\",\"job\":\"%s\",\"ts\":\"%s\"}",
                        (unsigned long long)seq, myo_event_type_str(type), job->id, ts);
    append(job, type, -1, text, len, seq);
}

/* The final event: its status, the error when failed, the result when there is one. */
static void append_final(struct myo_job *job, double t)
{
    enum myo_event_type type = job->status == MYO_JOB_SUCCEEDED ? MYO_EVENT_RESULT
                               : job->status == MYO_JOB_FAILED  ? MYO_EVENT_FAILED
                                                                : MYO_EVENT_CANCELLED;
    char ts[32];
    myo_log_format_time(t, ts, sizeof ts);
    uint64_t seq = job->next_seq++;
    char *msg = NULL;
    if (job->status == MYO_JOB_FAILED) {
        msg = myo_codec_encode_string(job->message, sizeof job->message);
        if (msg == NULL)
            return;
    }
    size_t hlen = 0;
    char *head = format(
        &hlen, "{\"seq\":%llu,\"type\":\"%s\",\"job\":\"%s\",\"ts\":\"%s\",\"status\":\"%s\"",
        (unsigned long long)seq, myo_event_type_str(type), job->id, ts,
        myo_job_status_str(job->status));
    size_t elen = 0;
    char *err = msg == NULL ? NULL
                            : format(&elen, ",\"error\":{\"reason\":\"%s\",\"message\":%s}",
                                     myo_job_reason_str(job->reason), msg);
    free(msg);
    size_t rlen = job->result != NULL ? job->result->len : 0;
    size_t len = hlen + elen + (rlen > 0 ? rlen + 10 : 0) + 1;
    char *text =
        head != NULL && (job->status != MYO_JOB_FAILED || err != NULL) ? malloc(len + 1) : NULL;
    if (text != NULL) {
        size_t off = 0;
        memcpy(text + off, head, hlen);
        off += hlen;
        if (err != NULL) {
            memcpy(text + off, err, elen);
            off += elen;
        }
        if (rlen > 0) {
            memcpy(text + off, ",\"result\":", 10);
            off += 10;
            memcpy(text + off, job->result->text, rlen);
            off += rlen;
        }
        text[off++] = '}';
        text[off] = '\0';
        len = off;
    }
    free(head);
    free(err);
    if (!append(job, type, -1, text, len, seq))
        myo_log(MYO_LOG_ERROR, "out of memory: a final event was lost");
}

/* ---- lifecycle ---- */

enum myo_submit myo_jobs_submit(struct myo_jobs *jobs, const char *request, size_t len,
                                double time_limit_s, const char *owner, struct myo_job **out)
{
    struct myo_job *job = calloc(1, sizeof *job);
    struct myo_blob *req = myo_blob_new(request, len);
    pthread_condattr_t ca;
    bool cond_ok = false;
    if (job != NULL && pthread_condattr_init(&ca) == 0) {
        pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
        cond_ok = pthread_cond_init(&job->cond, &ca) == 0;
        pthread_condattr_destroy(&ca);
    }
    if (job == NULL || req == NULL || !cond_ok) {
        myo_blob_unref(req);
        if (cond_ok)
            pthread_cond_destroy(&job->cond);
        free(job);
        return MYO_SUBMIT_NOMEM;
    }
    job->request = req;
    snprintf(job->owner, sizeof job->owner, "%s", owner != NULL ? owner : "");
    job->time_limit_s = time_limit_s;
    job->status = MYO_JOB_QUEUED;
    job->stride = 1;
    job->next_seq = 1;
    job->created_at = myo_log_wall_s();

    pthread_mutex_lock(&jobs->lock);
    if (jobs->draining || jobs->queue_len >= jobs->cfg.queue_size) {
        enum myo_submit why = jobs->draining ? MYO_SUBMIT_DRAINING : MYO_SUBMIT_FULL;
        if (jobs->draining)
            jobs->st.rejected_draining_total++;
        else
            jobs->st.rejected_full_total++;
        pthread_mutex_unlock(&jobs->lock);
        job->refs = 1;
        unref_locked(job); /* never shared: no lock needed */
        return why;
    }
    /* 128 random bits: a collision is not expected, but it costs nothing to rule out */
    unsigned b;
    for (;;) {
        new_id(job->id, ++jobs->next_serial);
        b = hash_id(job->id);
        struct myo_job *o = jobs->buckets[b];
        while (o != NULL && strcmp(o->id, job->id) != 0)
            o = o->hash_next;
        if (o == NULL)
            break;
    }
    job->hash_next = jobs->buckets[b];
    jobs->buckets[b] = job;
    job->in_table = true;
    job->refs = 2; /* the table's and the caller's */
    if (jobs->queue_tail != NULL)
        jobs->queue_tail->queue_next = job;
    else
        jobs->queue_head = job;
    jobs->queue_tail = job;
    jobs->queue_len++;
    jobs->st.submitted_total++;
    jobs->st.by_status[MYO_JOB_QUEUED]++;
    append_simple(job, MYO_EVENT_QUEUED, job->created_at);
    pthread_mutex_unlock(&jobs->lock);
    notify(jobs);
    *out = job;
    return MYO_SUBMIT_OK;
}

struct myo_job *myo_jobs_find(struct myo_jobs *jobs, const char *id)
{
    if (!myo_job_id_valid(id))
        return NULL;
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *job = jobs->buckets[hash_id(id)];
    while (job != NULL && strcmp(job->id, id) != 0)
        job = job->hash_next;
    if (job != NULL)
        job->refs++;
    pthread_mutex_unlock(&jobs->lock);
    return job;
}

void myo_jobs_unref(struct myo_jobs *jobs, struct myo_job *job)
{
    if (job == NULL)
        return;
    pthread_mutex_lock(&jobs->lock);
    unref_locked(job);
    pthread_mutex_unlock(&jobs->lock);
}

const char *myo_job_id(const struct myo_job *job)
{
    return job->id;
}

const char *myo_job_owner(const struct myo_job *job)
{
    return job->owner;
}

/* Removes a job from the hash (lock held); the caller drops the table's reference. */
static void unlink_hash(struct myo_jobs *jobs, struct myo_job *job)
{
    struct myo_job **p = &jobs->buckets[hash_id(job->id)];
    while (*p != NULL && *p != job)
        p = &(*p)->hash_next;
    if (*p == job)
        *p = job->hash_next;
    job->in_table = false;
}

static void unlink_queue(struct myo_jobs *jobs, struct myo_job *job)
{
    struct myo_job *prev = NULL, *q = jobs->queue_head;
    while (q != NULL && q != job) {
        prev = q;
        q = q->queue_next;
    }
    if (q == NULL)
        return;
    if (prev != NULL)
        prev->queue_next = job->queue_next;
    else
        jobs->queue_head = job->queue_next;
    if (jobs->queue_tail == job)
        jobs->queue_tail = prev;
    job->queue_next = NULL;
    jobs->queue_len--;
}

/* Moves a job into a final state (lock held): timestamps, counters, final event, the
 * finished FIFO, and forgetting the oldest finished job beyond the cap. */
static void finish_locked(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status st,
                          enum myo_job_reason reason, const char *message)
{
    double now = myo_log_wall_s();
    jobs->st.by_status[job->status]--;
    jobs->st.by_status[st]++;
    jobs->st.finished_total[st]++;
    if (st == MYO_JOB_FAILED)
        jobs->st.failed_by_reason[reason]++;
    if (job->status == MYO_JOB_RUNNING) {
        double d = myo_log_mono_s() - job->started_mono;
        if (d < 0)
            d = 0;
        jobs->st.solve_count++;
        jobs->st.solve_sum_s += d;
        for (int i = 0; i < MYO_SOLVE_BUCKETS; i++)
            if (d <= myo_solve_bucket_le[i])
                jobs->st.solve_buckets[i]++;
        jobs->st.solve_buckets[MYO_SOLVE_BUCKETS]++;
        jobs->recent[jobs->recent_i] = d;
        jobs->recent_i = (jobs->recent_i + 1) % RECENT_SOLVES;
        if (jobs->recent_n < RECENT_SOLVES)
            jobs->recent_n++;
    }
    job->status = st;
    job->reason = st == MYO_JOB_FAILED ? reason : MYO_REASON_NONE;
    snprintf(job->message, sizeof job->message, "%s", message != NULL ? message : "");
    job->finished_at = now;
    myo_blob_unref(job->request);
    job->request = NULL;
    append_final(job, now);
    pthread_cond_broadcast(&job->cond);

    if (jobs->done_tail != NULL)
        jobs->done_tail->done_next = job;
    else
        jobs->done_head = job;
    jobs->done_tail = job;
    jobs->done_len++;
    while (jobs->done_len > jobs->cfg.max_finished && jobs->done_head != NULL) {
        struct myo_job *old = jobs->done_head;
        jobs->done_head = old->done_next;
        if (jobs->done_head == NULL)
            jobs->done_tail = NULL;
        jobs->done_len--;
        jobs->st.by_status[old->status]--;
        jobs->st.evicted_total++;
        unlink_hash(jobs, old);
        unref_locked(old);
    }
}

enum myo_cancel myo_jobs_cancel(struct myo_jobs *jobs, struct myo_job *job)
{
    enum myo_cancel rc;
    pthread_mutex_lock(&jobs->lock);
    switch (job->status) {
    case MYO_JOB_QUEUED:
        unlink_queue(jobs, job);
        job->cancel_requested = true;
        finish_locked(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE, "cancelled while queued");
        rc = MYO_CANCEL_DONE;
        break;
    case MYO_JOB_RUNNING:
        rc = job->cancel_requested ? MYO_CANCEL_ALREADY : MYO_CANCEL_REQUESTED;
        job->cancel_requested = true;
        break;
    case MYO_JOB_CANCELLED:
        rc = MYO_CANCEL_ALREADY;
        break;
    default:
        rc = MYO_CANCEL_FINISHED;
        break;
    }
    pthread_mutex_unlock(&jobs->lock);
    if (rc == MYO_CANCEL_REQUESTED)
        notify(jobs);
    return rc;
}

void myo_jobs_view(struct myo_jobs *jobs, struct myo_job *job, struct myo_job_view *v)
{
    pthread_mutex_lock(&jobs->lock);
    memcpy(v->id, job->id, sizeof v->id);
    v->status = job->status;
    v->reason = job->reason;
    memcpy(v->message, job->message, sizeof v->message);
    v->created_at = job->created_at;
    v->started_at = job->started_at;
    v->finished_at = job->finished_at;
    v->time_limit_s = job->time_limit_s;
    v->cancel_requested = job->cancel_requested;
    v->last_seq = job->next_seq - 1;
    v->iterations = (int)job->iterations;
    v->progress = myo_blob_ref(job->progress);
    v->result = myo_blob_ref(job->result);
    pthread_mutex_unlock(&jobs->lock);
}

void myo_job_view_deinit(struct myo_job_view *v)
{
    myo_blob_unref(v->progress);
    myo_blob_unref(v->result);
    v->progress = v->result = NULL;
}

int myo_jobs_next_event(struct myo_jobs *jobs, struct myo_job *job, uint64_t after,
                        double timeout_s, struct myo_event *ev)
{
    struct timespec deadline;
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    double whole = floor(timeout_s);
    deadline.tv_sec += (time_t)whole;
    deadline.tv_nsec += (long)((timeout_s - whole) * 1e9);
    if (deadline.tv_nsec >= 1000000000L) {
        deadline.tv_sec++;
        deadline.tv_nsec -= 1000000000L;
    }
    int rc;
    bool timed_out = false;
    pthread_mutex_lock(&jobs->lock);
    for (;;) {
        /* the first slot with seq > after: the log is sorted by seq */
        int lo = 0, hi = job->n_log;
        while (lo < hi) {
            int mid = lo + (hi - lo) / 2;
            if (job->log[mid].seq <= after)
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo < job->n_log) {
            struct slot *s = &job->log[lo];
            ev->seq = s->seq;
            ev->type = s->type;
            ev->final = s->type >= MYO_EVENT_RESULT;
            ev->json = myo_blob_ref(s->json);
            rc = 1;
            break;
        }
        if (is_final(job->status)) {
            rc = -1;
            break;
        }
        if (jobs->stopping) {
            rc = -2;
            break;
        }
        if (timed_out || timeout_s <= 0) {
            rc = 0;
            break;
        }
        int w = pthread_cond_timedwait(&job->cond, &jobs->lock, &deadline);
        if (w == ETIMEDOUT)
            timed_out = true;
    }
    pthread_mutex_unlock(&jobs->lock);
    return rc;
}

struct myo_job *myo_jobs_take(struct myo_jobs *jobs, struct myo_blob **request,
                              double *time_limit_s, uint64_t *serial)
{
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *job = jobs->queue_head;
    if (job != NULL) {
        unlink_queue(jobs, job);
        jobs->st.by_status[MYO_JOB_QUEUED]--;
        jobs->st.by_status[MYO_JOB_RUNNING]++;
        job->status = MYO_JOB_RUNNING;
        job->started_at = myo_log_wall_s();
        job->started_mono = myo_log_mono_s();
        job->refs++;
        *request = job->request;
        job->request = NULL;
        *time_limit_s = job->time_limit_s;
        *serial = ++jobs->next_serial;
        append_simple(job, MYO_EVENT_STARTED, job->started_at);
    }
    pthread_mutex_unlock(&jobs->lock);
    return job;
}

void myo_jobs_progress(struct myo_jobs *jobs, struct myo_job *job, const char *json, size_t len)
{
    /* the record must be a non-empty object: its members are spliced into the event */
    if (len < 3 || json[0] != '{' || json[1] == '}' || json[len - 1] != '}')
        return;
    struct myo_blob *p = myo_blob_new(json, len);
    if (p == NULL)
        return;
    pthread_mutex_lock(&jobs->lock);
    if (job->status != MYO_JOB_RUNNING) {
        pthread_mutex_unlock(&jobs->lock);
        myo_blob_unref(p);
        return;
    }
    myo_blob_unref(job->progress);
    job->progress = p;
    long index = job->iterations++;
    if (index % job->stride == 0) {
        if (job->iteration_events >= jobs->cfg.max_events)
            thin_log(job);
        if (index % job->stride == 0) {
            uint64_t seq = job->next_seq++;
            size_t n = 0;
            /* json is not NUL-terminated: it points into the pool's receive buffer */
            char *text = format(&n, "{\"seq\":%llu,\"type\":\"iteration\",\"job\":\"%s\",%.*s",
                                (unsigned long long)seq, job->id, (int)(len - 1), json + 1);
            append(job, MYO_EVENT_ITERATION, index, text, n, seq);
        }
    }
    pthread_mutex_unlock(&jobs->lock);
}

void myo_jobs_finish(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status status,
                     enum myo_job_reason reason, const char *message, const char *result,
                     size_t result_len)
{
    struct myo_blob *r = result != NULL ? myo_blob_new(result, result_len) : NULL;
    pthread_mutex_lock(&jobs->lock);
    if (job->status == MYO_JOB_RUNNING) {
        myo_blob_unref(job->result);
        job->result = r;
        r = NULL;
        finish_locked(jobs, job, status, reason, message);
    }
    pthread_mutex_unlock(&jobs->lock);
    myo_blob_unref(r);
}

bool myo_jobs_cancel_requested(struct myo_jobs *jobs, struct myo_job *job)
{
    pthread_mutex_lock(&jobs->lock);
    bool c = job->cancel_requested;
    pthread_mutex_unlock(&jobs->lock);
    return c;
}

void myo_jobs_drain(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->draining = true;
    while (jobs->queue_head != NULL) {
        struct myo_job *job = jobs->queue_head;
        unlink_queue(jobs, job);
        finish_locked(jobs, job, MYO_JOB_FAILED, MYO_REASON_SHUTDOWN,
                      "the daemon is shutting down: the job was never started");
    }
    pthread_mutex_unlock(&jobs->lock);
}

bool myo_jobs_draining(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    bool d = jobs->draining;
    pthread_mutex_unlock(&jobs->lock);
    return d;
}

void myo_jobs_stop(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->stopping = true;
    for (int b = 0; b < HASH_BUCKETS; b++)
        for (struct myo_job *job = jobs->buckets[b]; job != NULL; job = job->hash_next)
            pthread_cond_broadcast(&job->cond);
    pthread_mutex_unlock(&jobs->lock);
}

void myo_jobs_stats(struct myo_jobs *jobs, struct myo_jobs_stats *out)
{
    pthread_mutex_lock(&jobs->lock);
    *out = jobs->st;
    out->queue_depth = jobs->queue_len;
    out->queue_capacity = jobs->cfg.queue_size;
    double sum = 0;
    for (int i = 0; i < jobs->recent_n; i++)
        sum += jobs->recent[i];
    out->mean_solve_s = jobs->recent_n > 0 ? sum / jobs->recent_n : 0;
    pthread_mutex_unlock(&jobs->lock);
}
