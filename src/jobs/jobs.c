/* src/jobs/jobs.c — the job table (see jobs.h).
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
 * Durability (store.h, optional): the table is the fast path and the cache; the store is the
 * truth across restarts. Store calls are made without the table lock, at fixed points: submit
 * (the insert commits before the job enters the table: submits are serialized by submit_lock,
 * so an idempotent duplicate always finds its original in the table), take (the start), every
 * MYO_STORE_SEQ_BLOCK events (a reservation of sequence numbers), a cancel, a re-queue, and
 * the end: finish_locked() puts the finished job on to_save (with a reference), written by
 * flush_saves() after the lock is released; one the store refuses waits on save_failed, is
 * retried by myo_jobs_maintain(), and is never evicted from memory meanwhile. A finished job
 * evicted from memory is read back from the store by myo_jobs_find().
 * A shared store (myo_store_shared(): several daemons on one PostgreSQL database, issue 21):
 * the queue is the store's, and this table holds only the jobs this daemon runs, and finished
 * ones. submit commits the job and returns a snapshot (a job object outside the table); take
 * claims the oldest queued job from the store (any daemon's submit) and puts it in the table
 * as running; it asks the store only when told the queue changed (a submit here, a NOTIFY
 * seen by the lease thread, a requeue) or every MYO_JOBS_CLAIM_POLL_S, never on every turn of
 * the pool. find of a job not in the table reads the store: a finished one is cached as
 * before, a live one is a snapshot. A snapshot reads as the table's job of its id when there
 * is one (this daemon claimed it since), else as the store says: next_event reads the store
 * every SNAPSHOT_REFRESH_S while it waits (the running daemon writes its progress and new
 * iteration events every MYO_JOBS_RENEW_S: publish_round), and cancel claims a queued job by
 * id to end it here, or sets the store's flag for the daemon that runs it. A job that goes back
 * to the queue (a worker died, the drain) leaves the table and becomes a snapshot. The lease
 * thread (lease_main) renews this daemon's leases every MYO_JOBS_RENEW_S, passes on cancels
 * set elsewhere, stops a run whose lease went to another daemon (lease_lost: it ends with no
 * final event, the job reads from the store again), queues again or ends the jobs of expired
 * leases (expire_round), and waits on LISTEN in between. It calls the store and takes the
 * table lock, never both at once; myo_jobs_stop() ends it (it wakes the pool, so before the
 * pool stops). The claim of a job's first start is also its start (one statement); its started
 * event reaches the store with the job's progress (publish_round) or its end. A run's end is
 * written before it is shown (end_locked, flush_saves): until the store has it the job reads
 * as running here too, and a run whose lease went elsewhere first shows no end at all, so a
 * job has one final event on every daemon.
 * Sweeps (issue #19): a job whose request is a sweep's plan is taken like any job (started,
 * its start stored, claimed under a lease when shared) but handed to the sweeps' runner
 * (sweeps.c, myo_jobs_set_sweeps) instead of the pool, which then takes the next one; the
 * runner appends its events (myo_jobs_append_event) and finishes it as the pool would.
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

#include "log/log.h"
#include "myoshare/codec.h"
#include "myoshare/sweep.h"
#include "store/store.h"

#define HASH_BUCKETS 4096
#define RECENT_SOLVES 64
#define LEASE_S_DEFAULT 15.0
#define SNAPSHOT_REFRESH_S 0.5 /* a stream of another daemon's job reads the store this often */
#define WAIT_SLICE_S 0.5       /* the lease thread looks at quit at least this often */

const double myo_solve_bucket_le[MYO_SOLVE_BUCKETS] = {0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1,
                                                       2.5,  5,     10,   30,  60,   120, 600};

struct myo_blob *myo_blob_new(const char *text, size_t len)
{
    struct myo_blob *b = malloc(sizeof *b + len + 1);
    if (b == NULL)
        return NULL;
    atomic_init(&b->refs, 1);
    b->len = len;
    b->parent = NULL;
    if (len > 0)
        memcpy(b->data, text, len);
    b->data[len] = '\0';
    b->text = b->data;
    return b;
}

struct myo_blob *myo_blob_slice(struct myo_blob *parent, size_t off, size_t len)
{
    struct myo_blob *b = malloc(sizeof *b);
    if (b == NULL)
        return NULL;
    atomic_init(&b->refs, 1);
    b->len = len;
    b->text = parent->text + off;
    b->parent = myo_blob_ref(parent);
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
    if (b != NULL && atomic_fetch_sub_explicit(&b->refs, 1, memory_order_acq_rel) == 1) {
        myo_blob_unref(b->parent);
        free(b);
    }
}

struct slot {
    uint64_t seq;
    enum myo_event_type type;
    long iteration; /* index of the progress record, -1 for other events */
    struct myo_blob *json;
};

struct myo_job {
    char id[MYO_JOB_ID_LEN + 1];
    char *owner;
    int refs;
    bool in_table;
    int attempts;          /* times started */
    uint64_t seq_reserved; /* the store knows sequence numbers up to this may be in use */
    bool unsaved;          /* final, but its final state is not in the store yet */
    /* shared store: a copy of the store's record of a job this daemon does not run (not in
     * the table; refreshed from the store), or a job that left the table unfinished */
    bool snapshot;
    double refreshed;       /* monotonic s of the snapshot's last read */
    bool lease_lost;        /* running here, but its lease went elsewhere: stop, write nothing */
    uint64_t published_seq; /* its events up to this are in the store (publish, claim) */
    /* shared store: the end of this run, shown only once the store has it (myo_jobs_finish):
     * its final event (numbered, timed), result and state, while it waits on to_save */
    struct myo_blob *end_event, *end_result;
    enum myo_job_status end_status;
    enum myo_job_reason end_reason;
    char end_message[256];
    uint64_t end_seq;
    double end_at, end_mono;
    long published_iterations;
    size_t cached_bytes; /* its result and events, counted in done_bytes while finished */
    struct myo_job *unsaved_next;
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
    size_t done_bytes; /* cached_bytes of the finished jobs listed */
    bool draining, stopping;
    void (*notify)(void *);
    void *notify_user;
    uint64_t next_serial;
    struct myo_jobs_stats st; /* counters; queue fields filled on read */
    /* finished jobs to write to the store (each holds a reference): to_save are new,
     * save_failed were refused by the store and wait for myo_jobs_maintain() */
    struct myo_job *to_save, *save_failed;
    pthread_mutex_t submit_lock; /* one submit at a time: store insert, then the table */
    double recent[RECENT_SOLVES];
    int recent_n, recent_i;
    /* a shared store (several daemons): the queue is the store's; see the DESIGN comment */
    bool shared;
    char daemon_id[MYO_JOB_ID_LEN + 1];
    bool claim_hint;    /* the queue may have changed: ask the store at the next take */
    double next_claim;  /* monotonic s: ask the store then even without a hint */
    long shared_queued; /* queued jobs in the store at the last count */
    bool quit;          /* the lease thread ends */
    bool listen_ok;     /* the lease thread's LISTEN works (its failures are logged once) */
    bool store_down;    /* the lease thread's last renewal failed: its errors not logged */
    pthread_t lease_thread;
    bool lease_started;
    /* the sweeps' runner (sweeps.c), set before the pool starts: takes the sweeps take finds */
    void (*sweep_fn)(void *user, struct myo_job *job, struct myo_blob *plan);
    void *sweep_user;
    /* told of every start, end and cancel request (myo_jobs_set_watch), lock held */
    void (*watch_fn)(void *user);
    void *watch_user;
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

static void *lease_main(void *arg);

enum myo_status myo_jobs_new(const struct myo_jobs_config *cfg, struct myo_jobs **out)
{
    struct myo_jobs *j = calloc(1, sizeof *j);
    if (j == NULL)
        return MYO_E_NOMEM;
    j->cfg = *cfg;
    if (j->cfg.max_events < 16)
        j->cfg.max_events = 16;
    if (j->cfg.max_attempts <= 0)
        j->cfg.max_attempts = 3;
    if (j->cfg.retain_s <= 0)
        j->cfg.retain_s = 7 * 86400.0;
    if (j->cfg.retain_jobs <= 0)
        j->cfg.retain_jobs = 10000;
    if (pthread_mutex_init(&j->lock, NULL) != 0) {
        free(j);
        return MYO_E_INTERNAL;
    }
    if (pthread_mutex_init(&j->submit_lock, NULL) != 0) {
        pthread_mutex_destroy(&j->lock);
        free(j);
        return MYO_E_INTERNAL;
    }
    j->shared = cfg->store != NULL && myo_store_shared(cfg->store);
    if (j->shared) {
        if (j->cfg.lease_s <= 0)
            j->cfg.lease_s = LEASE_S_DEFAULT;
        new_id(j->daemon_id, (uint64_t)getpid());
        j->claim_hint = true;
        j->listen_ok = true;
        if (pthread_create(&j->lease_thread, NULL, lease_main, j) != 0) {
            pthread_mutex_destroy(&j->lock);
            pthread_mutex_destroy(&j->submit_lock);
            free(j);
            return MYO_E_INTERNAL;
        }
        j->lease_started = true;
    }
    *out = j;
    return MYO_OK;
}

const char *myo_jobs_daemon_id(const struct myo_jobs *jobs)
{
    return jobs->shared ? jobs->daemon_id : NULL;
}

static void job_free(struct myo_job *job)
{
    for (int i = 0; i < job->n_log; i++)
        myo_blob_unref(job->log[i].json);
    free(job->log);
    myo_blob_unref(job->request);
    myo_blob_unref(job->progress);
    myo_blob_unref(job->result);
    myo_blob_unref(job->end_event);
    myo_blob_unref(job->end_result);
    free(job->owner);
    pthread_cond_destroy(&job->cond);
    free(job);
}

/* Drops a reference; the lock is held. */
static void unref_locked(struct myo_job *job)
{
    if (--job->refs == 0)
        job_free(job);
}

static void forget_unsaved(struct myo_jobs *jobs);
static void flush_saves(struct myo_jobs *jobs, bool retry);

/* Ends the lease thread (it may call the pool's notify: this comes before the pool stops).
 * Called by myo_jobs_stop() and myo_jobs_free(), from one thread; the second call is a no-op. */
static void stop_lease_thread(struct myo_jobs *jobs)
{
    if (!jobs->lease_started)
        return;
    pthread_mutex_lock(&jobs->lock);
    jobs->quit = true;
    pthread_mutex_unlock(&jobs->lock);
    pthread_join(jobs->lease_thread, NULL);
    jobs->lease_started = false;
}

void myo_jobs_free(struct myo_jobs *jobs)
{
    if (jobs == NULL)
        return;
    stop_lease_thread(jobs);
    flush_saves(jobs, true); /* a last try */
    forget_unsaved(jobs);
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
    pthread_mutex_destroy(&jobs->submit_lock);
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
static bool append_blob(struct myo_job *job, enum myo_event_type type, long iteration,
                        struct myo_blob *b, uint64_t seq);
static bool append(struct myo_job *job, enum myo_event_type type, long iteration, char *text,
                   size_t len, uint64_t seq)
{
    struct myo_blob *b = text != NULL ? myo_blob_new(text, len) : NULL;
    free(text);
    if (b == NULL)
        return false;
    return append_blob(job, type, iteration, b, seq);
}

/* Appends an event made before (b: its reference is taken). */
static bool append_blob(struct myo_job *job, enum myo_event_type type, long iteration,
                        struct myo_blob *b, uint64_t seq)
{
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

/* The result is the tail of the final event's text (append_final): the job keeps it as a slice
 * of that event, not as a second copy (a result can be tens of MB: issue #18). Lock held, or
 * the job not shared yet. */
static void share_result(struct myo_job *job)
{
    if (job->result == NULL || job->result->parent != NULL || job->n_log == 0)
        return;
    struct myo_blob *ev = job->log[job->n_log - 1].json;
    size_t n = job->result->len;
    if (job->log[job->n_log - 1].type < MYO_EVENT_RESULT || ev->len < n + 2 ||
        memcmp(ev->text + ev->len - 1 - n, job->result->text, n) != 0)
        return;
    struct myo_blob *slice = myo_blob_slice(ev, ev->len - 1 - n, n);
    if (slice == NULL)
        return;
    myo_blob_unref(job->result);
    job->result = slice;
}

/* A job read back from the store whose result was stored only in its final event (save_final):
 * the result is the slice after the event's first ,"result": key. What precedes that key in
 * append_final's text (numbers, the id, the time, the status, the error's reason and its
 * message, a JSON string in which every quote is escaped) cannot contain the key itself. */
static void result_from_final(struct myo_job *job)
{
    static const char key[] = ",\"result\":";
    if (job->result != NULL || job->n_log == 0 || job->log[job->n_log - 1].type != MYO_EVENT_RESULT)
        return;
    struct myo_blob *ev = job->log[job->n_log - 1].json;
    size_t k = sizeof key - 1, off = 0;
    while (off + k <= ev->len && memcmp(ev->text + off, key, k) != 0)
        off++;
    if (off + k > ev->len)
        return;
    off += k;
    if (off + 1 >= ev->len || ev->text[ev->len - 1] != '}')
        return;
    job->result = myo_blob_slice(ev, off, ev->len - 1 - off);
}

static enum myo_event_type final_type(enum myo_job_status status)
{
    return status == MYO_JOB_SUCCEEDED ? MYO_EVENT_RESULT
           : status == MYO_JOB_FAILED  ? MYO_EVENT_FAILED
                                       : MYO_EVENT_CANCELLED;
}

/* The text of a job's final event (numbered seq, at time t): its status, the error when
 * failed, the result when there is one. NULL when out of memory. */
static char *final_text(const char *id, enum myo_job_status status, enum myo_job_reason reason,
                        const char *message, size_t message_cap, const struct myo_blob *result,
                        double t, uint64_t seq, size_t *len_out)
{
    enum myo_event_type type = final_type(status);
    char ts[32];
    myo_log_format_time(t, ts, sizeof ts);
    char *msg = NULL;
    if (status == MYO_JOB_FAILED) {
        msg = myo_codec_encode_string(message, message_cap);
        if (msg == NULL)
            return NULL;
    }
    size_t hlen = 0;
    char *head = format(
        &hlen, "{\"seq\":%llu,\"type\":\"%s\",\"job\":\"%s\",\"ts\":\"%s\",\"status\":\"%s\"",
        (unsigned long long)seq, myo_event_type_str(type), id, ts, myo_job_status_str(status));
    size_t elen = 0;
    char *err = msg == NULL ? NULL
                            : format(&elen, ",\"error\":{\"reason\":\"%s\",\"message\":%s}",
                                     myo_job_reason_str(reason), msg);
    free(msg);
    size_t rlen = result != NULL ? result->len : 0;
    size_t len = hlen + elen + (rlen > 0 ? rlen + 10 : 0) + 1;
    char *text = head != NULL && (status != MYO_JOB_FAILED || err != NULL) ? malloc(len + 1) : NULL;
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
            memcpy(text + off, result->text, rlen);
            off += rlen;
        }
        text[off++] = '}';
        text[off] = '\0';
        *len_out = off;
    }
    free(head);
    free(err);
    return text;
}

/* The final event: its status, the error when failed, the result when there is one. */
static void append_final(struct myo_job *job, double t)
{
    uint64_t seq = job->next_seq++;
    size_t len = 0;
    char *text = final_text(job->id, job->status, job->reason, job->message, sizeof job->message,
                            job->result, t, seq, &len);
    if (text == NULL || !append(job, final_type(job->status), -1, text, len, seq))
        myo_log(MYO_LOG_ERROR, "out of memory: a final event was lost");
    share_result(job);
}

/* ---- the store (every call without the table lock) ---- */

static void log_store_error(const char *msg, const char *id, const struct myo_error *err)
{
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_ERROR, msg);
    if (id != NULL)
        myo_log_str(&l, "job", id);
    myo_log_str(&l, "error", err->message);
    myo_log_end(&l);
}

static void count_store_error(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->st.store_errors_total++;
    pthread_mutex_unlock(&jobs->lock);
}

enum saved { SAVE_FAILED = 0, SAVE_OK, SAVE_LOST };

/* Writes a finished job's final state and log. A finished job no longer changes, so its
 * fields are read without the lock (the caller holds a reference). In a shared store the
 * write is refused when the job's lease went to another daemon (SAVE_LOST): that run ends it. */
static enum saved save_final(struct myo_jobs *jobs, struct myo_job *job)
{
    /* the end of a run not shown yet (end_locked): no other thread changes the job but for
     * these two flags (the lease thread, a cancel) */
    bool ending = job->end_event != NULL, cancel = false;
    if (ending) {
        pthread_mutex_lock(&jobs->lock);
        bool lost = job->lease_lost; /* another run of it began here since: write nothing */
        cancel = job->cancel_requested;
        pthread_mutex_unlock(&jobs->lock);
        if (lost)
            return SAVE_LOST;
    }
    struct myo_store_event *ev = calloc((size_t)job->n_log + 1, sizeof *ev);
    if (ev == NULL)
        return SAVE_FAILED;
    for (int i = 0; i < job->n_log; i++)
        ev[i] = (struct myo_store_event){job->log[i].seq, job->log[i].type, job->log[i].json->text,
                                         job->log[i].json->len};
    if (ending)
        ev[job->n_log] = (struct myo_store_event){job->end_seq, final_type(job->end_status),
                                                  job->end_event->text, job->end_event->len};
    struct myo_store_record r = {
        .owner = job->owner,
        .status = job->status,
        .reason = job->reason,
        .message = job->message,
        .attempts = job->attempts,
        .started_at = job->started_at,
        .finished_at = job->finished_at,
        .cancel_requested = job->cancel_requested,
        .iterations = job->iterations,
        .progress = job->progress != NULL ? job->progress->text : NULL,
        .progress_len = job->progress != NULL ? job->progress->len : 0,
        /* a result shared with the final event is stored there only (result_from_final) */
        .result = job->result != NULL && job->result->parent == NULL ? job->result->text : NULL,
        .result_len = job->result != NULL && job->result->parent == NULL ? job->result->len : 0,
        .events = ev,
        .n_events = job->n_log,
    };
    if (ending) {
        /* the result is in the final event (result_from_final reads it back) */
        r.status = job->end_status;
        r.reason = job->end_reason;
        r.message = job->end_message;
        r.finished_at = job->end_at;
        r.cancel_requested = cancel;
        r.result = NULL;
        r.result_len = 0;
        r.n_events = job->n_log + 1;
    }
    memcpy(r.id, job->id, sizeof r.id);
    struct myo_error err;
    myo_error_clear(&err);
    bool lost = false;
    enum myo_status st =
        jobs->shared ? myo_store_finish_leased(jobs->cfg.store, &r, jobs->daemon_id, &lost, &err)
                     : myo_store_finish(jobs->cfg.store, &r, &err);
    free(ev);
    if (st != MYO_OK) {
        log_store_error("job store: cannot record a finished job (kept in memory, retried)",
                        job->id, &err);
        count_store_error(jobs);
        return SAVE_FAILED;
    }
    if (lost) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_WARN,
                      "job store: the job's lease went to another daemon: this run's end is "
                      "not written");
        myo_log_str(&l, "job", job->id);
        myo_log_str(&l, "status", myo_job_status_str(job->status));
        myo_log_end(&l);
        return SAVE_LOST;
    }
    return SAVE_OK;
}

static void forget_locked(struct myo_jobs *jobs, struct myo_job *job);

static void evict_locked(struct myo_jobs *jobs);
static void finish_locked(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status st,
                          enum myo_job_reason reason, const char *message);
static void drop_locked(struct myo_jobs *jobs, struct myo_job *job);

/* Writes every job on the to_save list (and, when retry, those that failed before); the
 * ones the store refuses go (back) to save_failed. */
static void flush_saves(struct myo_jobs *jobs, bool retry)
{
    if (jobs->cfg.store == NULL)
        return;
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *list = jobs->to_save;
    jobs->to_save = NULL;
    if (retry) {
        struct myo_job **tail = &list;
        while (*tail != NULL)
            tail = &(*tail)->unsaved_next;
        *tail = jobs->save_failed;
        jobs->save_failed = NULL;
    }
    pthread_mutex_unlock(&jobs->lock);
    while (list != NULL) {
        struct myo_job *job = list;
        list = job->unsaved_next;
        job->unsaved_next = NULL;
        enum saved ok = save_final(jobs, job);
        pthread_mutex_lock(&jobs->lock);
        if (ok != SAVE_FAILED) {
            job->unsaved = false;
            jobs->st.unsaved--;
            if (job->end_event != NULL) {
                /* a shared store's run: shown now that the store has it, or never */
                if (ok == SAVE_OK && job->status == MYO_JOB_RUNNING) {
                    myo_blob_unref(job->result);
                    job->result = job->end_result;
                    job->end_result = NULL;
                    finish_locked(jobs, job, job->end_status, job->end_reason, job->end_message);
                } else if (job->in_table) {
                    drop_locked(jobs, job); /* the store's record tells: another run's end */
                }
                myo_blob_unref(job->end_event);
                myo_blob_unref(job->end_result);
                job->end_event = job->end_result = NULL;
            } else if (ok == SAVE_LOST) {
                forget_locked(jobs, job); /* the store's record is the truth: read it there */
            }
            unref_locked(job);
            evict_locked(jobs); /* it may be evicted now: it is in the store */
        } else {
            job->unsaved_next = jobs->save_failed;
            jobs->save_failed = job;
        }
        pthread_mutex_unlock(&jobs->lock);
    }
}

/* ---- lifecycle ---- */

static struct myo_job *job_alloc(const char *owner)
{
    struct myo_job *job = calloc(1, sizeof *job);
    if (job == NULL)
        return NULL;
    pthread_condattr_t ca;
    bool cond_ok = false;
    if (pthread_condattr_init(&ca) == 0) {
        pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
        cond_ok = pthread_cond_init(&job->cond, &ca) == 0;
        pthread_condattr_destroy(&ca);
    }
    job->owner = strdup(owner != NULL ? owner : "");
    if (!cond_ok || job->owner == NULL) {
        if (cond_ok)
            pthread_cond_destroy(&job->cond);
        free(job->owner);
        free(job);
        return NULL;
    }
    job->stride = 1;
    job->next_seq = 1;
    return job;
}

/* Whether an id is in the table (lock held). */
static struct myo_job *lookup_locked(struct myo_jobs *jobs, const char *id)
{
    struct myo_job *o = jobs->buckets[hash_id(id)];
    while (o != NULL && strcmp(o->id, id) != 0)
        o = o->hash_next;
    return o;
}

static void link_hash(struct myo_jobs *jobs, struct myo_job *job)
{
    unsigned b = hash_id(job->id);
    job->hash_next = jobs->buckets[b];
    jobs->buckets[b] = job;
    job->in_table = true;
}

static void queue_tail_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    job->queue_next = NULL;
    if (jobs->queue_tail != NULL)
        jobs->queue_tail->queue_next = job;
    else
        jobs->queue_head = job;
    jobs->queue_tail = job;
    jobs->queue_len++;
}

struct myo_job *myo_jobs_find(struct myo_jobs *jobs, const char *id);

enum myo_submit myo_jobs_submit(struct myo_jobs *jobs, const char *request, size_t len,
                                double time_limit_s, const char *owner, const char *idem_key,
                                struct myo_job **out)
{
    struct myo_job *job = job_alloc(owner);
    struct myo_blob *req = myo_blob_new(request, len);
    if (job == NULL || req == NULL) {
        myo_blob_unref(req);
        if (job != NULL) {
            job->refs = 1;
            unref_locked(job); /* never shared: no lock needed */
        }
        return MYO_SUBMIT_NOMEM;
    }
    job->request = req;
    job->time_limit_s = time_limit_s;
    job->status = MYO_JOB_QUEUED;
    job->created_at = myo_log_wall_s();
    job->refs = 1;

    pthread_mutex_lock(&jobs->submit_lock);
    long shared_queued = 0;
    if (jobs->shared) {
        /* the queue is the store's, every daemon's jobs: --queue-size bounds it all */
        struct myo_error err;
        myo_error_clear(&err);
        if (myo_store_count_queued(jobs->cfg.store, &shared_queued, &err) != MYO_OK) {
            pthread_mutex_unlock(&jobs->submit_lock);
            log_store_error("job store: cannot accept a job", NULL, &err);
            count_store_error(jobs);
            unref_locked(job);
            return MYO_SUBMIT_STORE;
        }
    }
    pthread_mutex_lock(&jobs->lock);
    jobs->shared_queued = shared_queued;
    bool full = jobs->shared ? shared_queued >= jobs->cfg.queue_size
                             : jobs->queue_len >= jobs->cfg.queue_size;
    if (jobs->draining || full) {
        enum myo_submit why = jobs->draining ? MYO_SUBMIT_DRAINING : MYO_SUBMIT_FULL;
        pthread_mutex_unlock(&jobs->lock);
        /* a retry of a job accepted before is answered with it even now: a refusal (503)
         * must mean that nothing was accepted, and this was (issue #18) */
        enum myo_store_insert k = MYO_STORE_ABSENT;
        char existing[MYO_JOB_ID_LEN + 1] = "";
        if (idem_key != NULL && jobs->cfg.store != NULL) {
            struct myo_store_record key = {.owner = job->owner,
                                           .idem_key = idem_key,
                                           .request = req->text,
                                           .request_len = req->len};
            struct myo_error err;
            myo_error_clear(&err);
            k = myo_store_find_key(jobs->cfg.store, &key, existing, &err);
            if (k == MYO_STORE_FAILED) {
                log_store_error("job store: cannot look up an idempotency key", NULL, &err);
                count_store_error(jobs);
            }
        }
        struct myo_job *other = k == MYO_STORE_SAME ? myo_jobs_find(jobs, existing) : NULL;
        if (k == MYO_STORE_ABSENT || k == MYO_STORE_FAILED ||
            (k == MYO_STORE_SAME && other == NULL)) {
            pthread_mutex_lock(&jobs->lock);
            if (why == MYO_SUBMIT_DRAINING)
                jobs->st.rejected_draining_total++;
            else
                jobs->st.rejected_full_total++;
            pthread_mutex_unlock(&jobs->lock);
        }
        pthread_mutex_unlock(&jobs->submit_lock);
        unref_locked(job);
        if (k == MYO_STORE_CONFLICT)
            return MYO_SUBMIT_CONFLICT;
        if (other != NULL) {
            *out = other;
            return MYO_SUBMIT_EXISTS;
        }
        return why;
    }
    /* 128 random bits: a collision is not expected, but it costs nothing to rule out */
    do
        new_id(job->id, ++jobs->next_serial);
    while (lookup_locked(jobs, job->id) != NULL);
    pthread_mutex_unlock(&jobs->lock);
    /* the job is not shared yet: its queued event is made without the lock */
    append_simple(job, MYO_EVENT_QUEUED, job->created_at);
    job->seq_reserved = MYO_STORE_SEQ_BLOCK;

    if (jobs->cfg.store != NULL) {
        struct myo_store_event ev = {0};
        if (job->n_log > 0)
            ev = (struct myo_store_event){job->log[0].seq, job->log[0].type, job->log[0].json->text,
                                          job->log[0].json->len};
        struct myo_store_record r = {
            .owner = job->owner,
            .idem_key = idem_key,
            .request = req->text,
            .request_len = req->len,
            .status = MYO_JOB_QUEUED,
            .created_at = job->created_at,
            .time_limit_s = time_limit_s,
            .seq_reserved = job->seq_reserved,
            .events = &ev,
            .n_events = job->n_log > 0 ? 1 : 0,
        };
        memcpy(r.id, job->id, sizeof r.id);
        char existing[MYO_JOB_ID_LEN + 1] = "";
        struct myo_error err;
        myo_error_clear(&err);
        enum myo_store_insert ir = myo_store_insert(jobs->cfg.store, &r, existing, &err);
        if (ir != MYO_STORE_INSERTED) {
            unref_locked(job);
            if (ir == MYO_STORE_FAILED) {
                pthread_mutex_unlock(&jobs->submit_lock);
                log_store_error("job store: cannot accept a job", NULL, &err);
                count_store_error(jobs);
                return MYO_SUBMIT_STORE;
            }
            /* the key's job was committed by an earlier submit, which has put it in the
             * table already (submits are serialized): find loads it when it was evicted */
            struct myo_job *other = ir == MYO_STORE_SAME ? myo_jobs_find(jobs, existing) : NULL;
            pthread_mutex_unlock(&jobs->submit_lock);
            if (ir == MYO_STORE_CONFLICT)
                return MYO_SUBMIT_CONFLICT;
            if (other == NULL)
                return MYO_SUBMIT_STORE;
            *out = other;
            return MYO_SUBMIT_EXISTS;
        }
    }

    pthread_mutex_lock(&jobs->lock);
    jobs->st.submitted_total++;
    if (jobs->shared) {
        /* queued in the store, for whichever daemon claims it first (myo_jobs_take): the
         * caller gets a snapshot, not a job of the table */
        job->snapshot = true;
        job->refreshed = myo_log_mono_s();
        jobs->claim_hint = true;
        jobs->shared_queued++;
    } else {
        link_hash(jobs, job);
        job->refs = 2; /* the table's and the caller's */
        queue_tail_locked(jobs, job);
        jobs->st.by_status[MYO_JOB_QUEUED]++;
    }
    pthread_mutex_unlock(&jobs->lock);
    pthread_mutex_unlock(&jobs->submit_lock);
    notify(jobs);
    *out = job;
    return MYO_SUBMIT_OK;
}

/* A job made from a store record (not in the table yet; refs 1); NULL when out of memory. */
static struct myo_job *job_from_record(const struct myo_store_record *r)
{
    struct myo_job *job = job_alloc(r->owner);
    if (job == NULL)
        return NULL;
    job->refs = 1;
    memcpy(job->id, r->id, sizeof job->id);
    job->status = r->status;
    job->reason = r->reason;
    snprintf(job->message, sizeof job->message, "%s", r->message != NULL ? r->message : "");
    job->attempts = r->attempts;
    job->created_at = r->created_at;
    job->started_at = r->started_at;
    job->finished_at = r->finished_at;
    job->time_limit_s = r->time_limit_s;
    job->cancel_requested = r->cancel_requested;
    job->iterations = r->iterations;
    job->seq_reserved = r->seq_reserved;
    bool ok = true;
    if (!is_final(r->status) && r->request != NULL)
        ok = (job->request = myo_blob_new(r->request, r->request_len)) != NULL;
    if (ok && r->progress != NULL)
        ok = (job->progress = myo_blob_new(r->progress, r->progress_len)) != NULL;
    if (ok && r->result != NULL)
        ok = (job->result = myo_blob_new(r->result, r->result_len)) != NULL;
    uint64_t last = 0;
    for (int i = 0; ok && i < r->n_events; i++) {
        char *text = malloc(r->events[i].len + 1);
        if (text != NULL)
            memcpy(text, r->events[i].json, r->events[i].len);
        ok = append(job, r->events[i].type, r->events[i].type == MYO_EVENT_ITERATION ? 0 : -1, text,
                    r->events[i].len, r->events[i].seq);
        last = r->events[i].seq;
    }
    if (!ok) {
        unref_locked(job);
        return NULL;
    }
    share_result(job);
    result_from_final(job);
    /* numbers up to seq_reserved may have reached a client before a crash */
    job->next_seq = (last > r->seq_reserved ? last : r->seq_reserved) + 1;
    if (is_final(r->status))
        job->next_seq = last + 1; /* nothing follows: last_event is the final event */
    return job;
}

/* Caches a finished job read from the store (lock held): the finished FIFO, with eviction. */
static void add_done_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    /* a result shared with the final event (share_result) is counted once, with the event */
    size_t bytes = job->result != NULL && job->result->parent == NULL ? job->result->len : 0;
    for (int i = 0; i < job->n_log; i++)
        bytes += job->log[i].json->len;
    job->cached_bytes = bytes;
    jobs->done_bytes += bytes;
    job->done_next = NULL;
    if (jobs->done_tail != NULL)
        jobs->done_tail->done_next = job;
    else
        jobs->done_head = job;
    jobs->done_tail = job;
    jobs->done_len++;
}

/* Whether two owners (hex digests, or "") are the same, in time that depends on their lengths
 * only, not on where they differ. */
static bool owner_equal(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    unsigned diff = na != nb;
    for (size_t i = 0; i < na; i++)
        diff |= (unsigned char)a[i] ^ (unsigned char)(i < nb ? b[i] : 0);
    return diff == 0;
}

/* The job, as a new reference: any owner's (owner NULL) or only owner's. */
static struct myo_job *find(struct myo_jobs *jobs, const char *id, const char *owner)
{
    if (!myo_job_id_valid(id))
        return NULL;
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *job = lookup_locked(jobs, id);
    if (job != NULL && owner != NULL && !owner_equal(job->owner, owner))
        job = NULL; /* another owner's: looked for in the store like a job not in memory */
    if (job != NULL)
        job->refs++;
    pthread_mutex_unlock(&jobs->lock);
    if (job != NULL || jobs->cfg.store == NULL)
        return job;
    /* not cached: a finished job the table evicted (a live one is always in the table, but
     * in a shared store, where it may be another daemon's: a snapshot) */
    struct myo_store_record *r = NULL;
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_get_owned(jobs->cfg.store, id, owner, &r, &err) != MYO_OK) {
        log_store_error("job store: cannot read a job", id, &err);
        count_store_error(jobs);
        return NULL;
    }
    if (r == NULL || (!is_final(r->status) && !jobs->shared)) {
        myo_store_record_free(r);
        return NULL;
    }
    struct myo_job *loaded = job_from_record(r);
    myo_store_record_free(r);
    if (loaded == NULL)
        return NULL;
    if (!is_final(loaded->status)) {
        /* another daemon's (or nobody's yet): a snapshot, read again while it is followed */
        loaded->snapshot = true;
        loaded->refreshed = myo_log_mono_s();
        return loaded;
    }
    pthread_mutex_lock(&jobs->lock);
    job = lookup_locked(jobs, id); /* another thread may have loaded it meanwhile */
    if (job == NULL) {
        job = loaded;
        loaded = NULL;
        link_hash(jobs, job);
        job->refs = 1;
        jobs->st.by_status[job->status]++;
        add_done_locked(jobs, job);
        evict_locked(jobs);
    }
    job->refs++;
    if (loaded != NULL)
        unref_locked(loaded);
    pthread_mutex_unlock(&jobs->lock);
    return job;
}

struct list_fill {
    struct myo_job_summary *out;
    long n, max;
};

static void list_one(void *user, const struct myo_store_summary *s)
{
    struct list_fill *f = user;
    if (f->n >= f->max)
        return;
    struct myo_job_summary *o = &f->out[f->n++];
    memcpy(o->id, s->id, sizeof o->id);
    o->status = s->status;
    o->created_at = s->created_at;
    o->started_at = s->started_at;
    o->finished_at = s->finished_at;
}

long myo_jobs_list_owned(struct myo_jobs *jobs, const char *owner, struct myo_job_summary *out,
                         long max)
{
    if (jobs->cfg.store == NULL || max <= 0)
        return 0;
    struct list_fill f = {out, 0, max};
    struct myo_error err;
    myo_error_clear(&err);
    /* the store first, without the lock (it has its own); then the table's newer state */
    if (myo_store_list_owned(jobs->cfg.store, owner != NULL ? owner : "", max, list_one, &f,
                             &err) != MYO_OK) {
        log_store_error("job store: cannot list the jobs", NULL, &err);
        count_store_error(jobs);
        return -1;
    }
    pthread_mutex_lock(&jobs->lock);
    for (long i = 0; i < f.n; i++) {
        const struct myo_job *job = lookup_locked(jobs, out[i].id);
        if (job == NULL)
            continue;
        out[i].status = job->status;
        out[i].started_at = job->started_at;
        out[i].finished_at = job->finished_at;
    }
    pthread_mutex_unlock(&jobs->lock);
    return f.n;
}

struct myo_job *myo_jobs_find(struct myo_jobs *jobs, const char *id)
{
    return find(jobs, id, NULL);
}

struct myo_job *myo_jobs_find_owned(struct myo_jobs *jobs, const char *id, const char *owner)
{
    return find(jobs, id, owner != NULL ? owner : "");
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
    /* an end the store has already (a shared store's run: end_event, written first) */
    bool saved = job->end_event != NULL;
    double now = saved ? job->end_at : myo_log_wall_s();
    jobs->st.by_status[job->status]--;
    jobs->st.by_status[st]++;
    jobs->st.finished_total[st]++;
    if (st == MYO_JOB_FAILED)
        jobs->st.failed_by_reason[reason]++;
    /* a sweep's time is its variants' (each a job): not a solve of its own, and not in the
     * mean that Retry-After is estimated from */
    bool sweep = job->request != NULL && myo_sweep_plan_is(job->request->text, job->request->len);
    if (job->status == MYO_JOB_RUNNING && !sweep) {
        double d = (saved ? job->end_mono : myo_log_mono_s()) - job->started_mono;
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
    if (saved) {
        if (!append_blob(job, final_type(st), -1, job->end_event, job->end_seq))
            myo_log(MYO_LOG_ERROR, "out of memory: a final event was lost");
        job->end_event = NULL;
        share_result(job);
    } else {
        append_final(job, now);
    }
    pthread_cond_broadcast(&job->cond);
    if (jobs->cfg.store != NULL && !saved) {
        /* written by the caller once the lock is released (flush_saves) */
        job->unsaved = true;
        job->refs++;
        job->unsaved_next = jobs->to_save;
        jobs->to_save = job;
        jobs->st.unsaved++;
    }
    add_done_locked(jobs, job);
    evict_locked(jobs);
    if (jobs->watch_fn != NULL)
        jobs->watch_fn(jobs->watch_user);
}

/* Forgets the oldest finished jobs beyond the cache size (lock held); one whose final state
 * is not in the store yet stays, and with it those after it. */
static void evict_locked(struct myo_jobs *jobs)
{
    size_t max_bytes = jobs->cfg.max_finished_bytes;
    while ((jobs->done_len > jobs->cfg.max_finished ||
            (max_bytes > 0 && jobs->done_bytes > max_bytes)) &&
           jobs->done_head != NULL && !jobs->done_head->unsaved) {
        struct myo_job *old = jobs->done_head;
        jobs->done_head = old->done_next;
        if (jobs->done_head == NULL)
            jobs->done_tail = NULL;
        jobs->done_len--;
        jobs->done_bytes -= old->cached_bytes;
        jobs->st.by_status[old->status]--;
        jobs->st.evicted_total++;
        unlink_hash(jobs, old);
        unref_locked(old);
    }
}

/* ---- the shared store: snapshots of jobs this daemon does not run ---- */

/* The job to read for job (lock held): job itself, or, for a snapshot, the table's job of
 * that id when this daemon has one (it claimed the job since, or holds it finished). */
static struct myo_job *live_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    if (!job->snapshot || job->in_table)
        return job;
    struct myo_job *t = lookup_locked(jobs, job->id);
    return t != NULL ? t : job;
}

/* Reads a snapshot's job again from the store (without the lock): its state, and the events
 * the store has after those the snapshot holds. */
static void refresh_snapshot(struct myo_jobs *jobs, struct myo_job *job)
{
    struct myo_store_record *r = NULL;
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_get(jobs->cfg.store, job->id, &r, &err) != MYO_OK) {
        log_store_error("job store: cannot read a job", job->id, &err);
        count_store_error(jobs);
    }
    pthread_mutex_lock(&jobs->lock);
    job->refreshed = myo_log_mono_s();
    if (r != NULL && !is_final(job->status)) {
        job->status = r->status;
        job->reason = r->reason;
        snprintf(job->message, sizeof job->message, "%s", r->message != NULL ? r->message : "");
        job->attempts = r->attempts;
        job->started_at = r->started_at;
        job->finished_at = r->finished_at;
        job->cancel_requested = r->cancel_requested;
        job->iterations = r->iterations;
        if (r->progress != NULL) {
            struct myo_blob *p = myo_blob_new(r->progress, r->progress_len);
            if (p != NULL) {
                myo_blob_unref(job->progress);
                job->progress = p;
            }
        }
        if (r->result != NULL && job->result == NULL)
            job->result = myo_blob_new(r->result, r->result_len);
        uint64_t last = job->n_log > 0 ? job->log[job->n_log - 1].seq : 0;
        for (int i = 0; i < r->n_events; i++) {
            if (r->events[i].seq <= last)
                continue;
            char *text = malloc(r->events[i].len + 1);
            if (text != NULL)
                memcpy(text, r->events[i].json, r->events[i].len);
            append(job, r->events[i].type, -1, text, r->events[i].len, r->events[i].seq);
        }
        if (job->n_log > 0 && job->log[job->n_log - 1].seq >= job->next_seq)
            job->next_seq = job->log[job->n_log - 1].seq + 1;
        if (is_final(job->status)) {
            share_result(job);
            result_from_final(job);
        }
        pthread_cond_broadcast(&job->cond);
    }
    pthread_mutex_unlock(&jobs->lock);
    myo_store_record_free(r);
}

/* A job of the table leaves it unfinished (lock held): it is the store's now (queued again
 * for any daemon). The caller's reference stays; the job reads as a snapshot from now on. */
static void drop_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    jobs->st.by_status[job->status]--;
    unlink_hash(jobs, job);
    job->snapshot = true;
    job->refreshed = 0;
    pthread_cond_broadcast(&job->cond);
    unref_locked(job); /* the table's */
}

static enum myo_cancel cancel_shared(struct myo_jobs *jobs, struct myo_job *job);

enum myo_cancel myo_jobs_cancel(struct myo_jobs *jobs, struct myo_job *job)
{
    enum myo_cancel rc;
    pthread_mutex_lock(&jobs->lock);
    if (job->snapshot && !job->in_table) {
        struct myo_job *t = live_locked(jobs, job);
        if (t != job)
            t->refs++;
        pthread_mutex_unlock(&jobs->lock);
        if (t == job)
            return cancel_shared(jobs, job);
        rc = myo_jobs_cancel(jobs, t);
        myo_jobs_unref(jobs, t);
        return rc;
    }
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
        if (rc == MYO_CANCEL_REQUESTED && jobs->watch_fn != NULL)
            jobs->watch_fn(jobs->watch_user); /* a sweep's runner cancels its variants now */
        break;
    case MYO_JOB_CANCELLED:
        rc = MYO_CANCEL_ALREADY;
        break;
    default:
        rc = MYO_CANCEL_FINISHED;
        break;
    }
    pthread_mutex_unlock(&jobs->lock);
    if (rc == MYO_CANCEL_DONE)
        flush_saves(jobs, false);
    if (rc == MYO_CANCEL_REQUESTED && jobs->cfg.store != NULL) {
        /* so that a restart does not run it again; the cancel itself stands regardless */
        struct myo_error err;
        myo_error_clear(&err);
        if (myo_store_cancel(jobs->cfg.store, job->id, &err) != MYO_OK) {
            log_store_error("job store: cannot record a cancel", job->id, &err);
            count_store_error(jobs);
        }
    }
    if (rc == MYO_CANCEL_REQUESTED)
        notify(jobs);
    return rc;
}

void myo_jobs_view(struct myo_jobs *jobs, struct myo_job *job, struct myo_job_view *v)
{
    pthread_mutex_lock(&jobs->lock);
    job = live_locked(jobs, job);
    memcpy(v->id, job->id, sizeof v->id);
    v->status = job->status;
    v->reason = job->reason;
    memcpy(v->message, job->message, sizeof v->message);
    v->created_at = job->created_at;
    v->started_at = job->started_at;
    v->finished_at = job->finished_at;
    v->time_limit_s = job->time_limit_s;
    v->attempts = job->attempts;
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
    struct myo_job *const asked = job;
    pthread_mutex_lock(&jobs->lock);
    for (;;) {
        /* a snapshot follows the table's job of its id while there is one, else the store */
        if (job != asked)
            unref_locked(job);
        job = live_locked(jobs, asked);
        if (job != asked)
            job->refs++;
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
        struct timespec until = deadline;
        if (job == asked && job->snapshot) {
            /* nobody here appends to it: read the store every SNAPSHOT_REFRESH_S */
            double due = job->refreshed + SNAPSHOT_REFRESH_S;
            if (myo_log_mono_s() >= due) {
                pthread_mutex_unlock(&jobs->lock);
                refresh_snapshot(jobs, job);
                pthread_mutex_lock(&jobs->lock);
                continue;
            }
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            double left = due - myo_log_mono_s();
            now.tv_sec += (time_t)floor(left);
            now.tv_nsec += (long)((left - floor(left)) * 1e9);
            if (now.tv_nsec >= 1000000000L) {
                now.tv_sec++;
                now.tv_nsec -= 1000000000L;
            }
            if (now.tv_sec < until.tv_sec ||
                (now.tv_sec == until.tv_sec && now.tv_nsec < until.tv_nsec))
                until = now;
        }
        int w = pthread_cond_timedwait(&job->cond, &jobs->lock, &until);
        if (w == ETIMEDOUT) {
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            timed_out = now.tv_sec > deadline.tv_sec ||
                        (now.tv_sec == deadline.tv_sec && now.tv_nsec >= deadline.tv_nsec);
        }
    }
    if (job != asked)
        unref_locked(job);
    pthread_mutex_unlock(&jobs->lock);
    return rc;
}

static void replace_locked(struct myo_jobs *jobs, const char *id);
static void lease_error(struct myo_jobs *jobs, const char *msg, const char *id,
                        const struct myo_error *err);

/* A job claimed from the shared store (the oldest queued, or id), into the table as running;
 * NULL when none was claimed. Lock not held. A claim of the oldest is also its start, at
 * started_at: *started_written says whether the store knows all of it then (a first start,
 * whose started event goes to the store with its progress or its end: publish_round,
 * save_final), else myo_jobs_take writes the start (a job that ran before: its events are
 * numbered above a new reservation, which must be in the store before a client sees one). */
static struct myo_job *claim_shared(struct myo_jobs *jobs, const char *id, double started_at,
                                    bool *started_written)
{
    if (started_written != NULL)
        *started_written = false;
    pthread_mutex_lock(&jobs->lock);
    bool ask =
        !jobs->draining && (id != NULL || jobs->claim_hint || myo_log_mono_s() >= jobs->next_claim);
    pthread_mutex_unlock(&jobs->lock);
    if (!ask)
        return NULL;
    struct myo_store_record *r = NULL;
    struct myo_error err;
    myo_error_clear(&err);
    enum myo_status st = myo_store_claim(jobs->cfg.store, jobs->daemon_id, jobs->cfg.lease_s, id,
                                         id == NULL ? started_at : 0, &r, &err);
    if (st != MYO_OK)
        lease_error(jobs, "job store: cannot claim a job", id, &err);
    struct myo_job *job = r != NULL ? job_from_record(r) : NULL;
    if (r != NULL && job == NULL) {
        /* out of memory: back to the queue, for this daemon or another */
        myo_error_clear(&err);
        if (id == NULL)
            myo_store_requeue(jobs->cfg.store, r->id, r->attempts - 1, &err);
    }
    bool never_started = r != NULL && r->started_at <= 0;
    myo_store_record_free(r);
    pthread_mutex_lock(&jobs->lock);
    if (id == NULL && job == NULL) {
        jobs->claim_hint = false;
        jobs->next_claim = myo_log_mono_s() + MYO_JOBS_CLAIM_POLL_S;
    }
    if (job != NULL) {
        /* a job never started has shown its queued event only: no need to jump the
         * reservation (job_from_record numbers a job that ran before above it) */
        if (never_started && job->n_log > 0)
            job->next_seq = job->log[job->n_log - 1].seq + 1;
        bool reserve = job->next_seq > job->seq_reserved;
        if (reserve)
            job->seq_reserved = job->next_seq - 1 + MYO_STORE_SEQ_BLOCK;
        if (started_written != NULL)
            *started_written = never_started && !reserve;
        /* the events read with it are in the store: publish_round sends only newer ones */
        job->published_seq = job->n_log > 0 ? job->log[job->n_log - 1].seq : 0;
        replace_locked(jobs, job->id);
        link_hash(jobs, job);
        job->refs = 1; /* the table's */
        jobs->st.by_status[job->status]++;
    }
    pthread_mutex_unlock(&jobs->lock);
    return job;
}

static struct myo_job *take_one(struct myo_jobs *jobs, struct myo_blob **request,
                                double *time_limit_s, uint64_t *serial);

void myo_jobs_set_sweeps(struct myo_jobs *jobs,
                         void (*fn)(void *user, struct myo_job *job, struct myo_blob *plan),
                         void *user)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->sweep_fn = fn;
    jobs->sweep_user = user;
    pthread_mutex_unlock(&jobs->lock);
}

void myo_jobs_set_watch(struct myo_jobs *jobs, void (*fn)(void *user), void *user)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->watch_fn = fn;
    jobs->watch_user = user;
    pthread_mutex_unlock(&jobs->lock);
}

struct myo_job *myo_jobs_take(struct myo_jobs *jobs, struct myo_blob **request,
                              double *time_limit_s, uint64_t *serial)
{
    for (;;) {
        struct myo_job *job = take_one(jobs, request, time_limit_s, serial);
        /* a sweep (running now, its start stored) is the sweeps' runner's, not a worker's;
         * sweep_fn is set before the pool's thread exists and never changes after */
        if (job == NULL || jobs->sweep_fn == NULL || *request == NULL ||
            !myo_sweep_plan_is((*request)->text, (*request)->len))
            return job;
        jobs->sweep_fn(jobs->sweep_user, job, *request); /* takes both references */
        *request = NULL;
    }
}

/* Reserves event sequence numbers in the store before the job's next event can use one
 * (store.h); lock held, released meanwhile. */
static void reserve_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    if (jobs->cfg.store == NULL || job->next_seq + 1 <= job->seq_reserved)
        return;
    uint64_t want = job->next_seq + MYO_STORE_SEQ_BLOCK;
    pthread_mutex_unlock(&jobs->lock);
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_reserve(jobs->cfg.store, job->id, want, &err) != MYO_OK) {
        log_store_error("job store: cannot reserve event numbers", job->id, &err);
        count_store_error(jobs);
    }
    pthread_mutex_lock(&jobs->lock);
    if (want > job->seq_reserved)
        job->seq_reserved = want;
}

void myo_jobs_append_event(struct myo_jobs *jobs, struct myo_job *job, enum myo_event_type type,
                           const char *json, size_t len)
{
    if (len < 3 || json[0] != '{' || json[1] == '}' || json[len - 1] != '}')
        return;
    pthread_mutex_lock(&jobs->lock);
    reserve_locked(jobs, job);
    if (job->status == MYO_JOB_RUNNING && !job->lease_lost) {
        uint64_t seq = job->next_seq++;
        size_t n = 0;
        char *text =
            format(&n, "{\"seq\":%llu,\"type\":\"%s\",\"job\":\"%s\",%.*s", (unsigned long long)seq,
                   myo_event_type_str(type), job->id, (int)(len - 1), json + 1);
        append(job, type, -1, text, n, seq);
    }
    pthread_mutex_unlock(&jobs->lock);
}

static struct myo_job *take_one(struct myo_jobs *jobs, struct myo_blob **request,
                                double *time_limit_s, uint64_t *serial)
{
    double now = myo_log_wall_s();
    bool started_written = false;
    struct myo_job *claimed = jobs->shared ? claim_shared(jobs, NULL, now, &started_written) : NULL;
    if (jobs->shared && claimed == NULL)
        return NULL;
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *job = jobs->shared ? claimed : jobs->queue_head;
    if (job != NULL) {
        if (!jobs->shared) {
            unlink_queue(jobs, job);
            jobs->st.by_status[MYO_JOB_QUEUED]--;
            jobs->st.by_status[MYO_JOB_RUNNING]++;
        }
        job->status = MYO_JOB_RUNNING;
        job->started_at = jobs->shared ? now : myo_log_wall_s(); /* shared: the claim's */
        job->started_mono = myo_log_mono_s();
        if (!jobs->shared)
            job->attempts++; /* else the claim counted it in the store */
        job->refs++;
        *request = myo_blob_ref(job->request); /* kept: a crashed run is queued again */
        *time_limit_s = job->time_limit_s;
        *serial = ++jobs->next_serial;
        append_simple(job, MYO_EVENT_STARTED, job->started_at);
        if (jobs->watch_fn != NULL)
            jobs->watch_fn(jobs->watch_user);
    }
    pthread_mutex_unlock(&jobs->lock);
    if (job != NULL && jobs->cfg.store != NULL && !started_written) {
        /* only the pool's thread appends to a running job's log: the started event is the
         * last one, and stays put while it is written */
        const struct slot *sl = &job->log[job->n_log - 1];
        struct myo_store_event ev = {sl->seq, sl->type, sl->json->text, sl->json->len};
        struct myo_error err;
        myo_error_clear(&err);
        if (myo_store_started(jobs->cfg.store, job->id, job->started_at, job->attempts,
                              job->seq_reserved, &ev, &err) != MYO_OK) {
            /* the run goes on: its end is written in full; a crash before then runs it again */
            log_store_error("job store: cannot record a start", job->id, &err);
            count_store_error(jobs);
        }
    }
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
    /* the store must know of a sequence number before a client can see it (store.h) */
    reserve_locked(jobs, job);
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

/* The end of a run in a shared store (lock held): its final event is made now but shown only
 * once the store has it, as the other daemons see it (flush_saves); until then the job reads
 * as running here. A run whose lease went to another daemon meanwhile (a pause, a partition
 * longer than the lease) is refused by the store and shows no end at all: the other run's is
 * the job's one final event. False when out of memory (then it ends as without a store). */
static bool end_locked(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status status,
                       enum myo_job_reason reason, const char *message, struct myo_blob *result)
{
    double now = myo_log_wall_s();
    char msg[sizeof job->end_message];
    snprintf(msg, sizeof msg, "%s", message != NULL ? message : "");
    size_t len = 0;
    char *text = final_text(job->id, status, status == MYO_JOB_FAILED ? reason : MYO_REASON_NONE,
                            msg, sizeof msg, result, now, job->next_seq, &len);
    struct myo_blob *ev = text != NULL ? myo_blob_new(text, len) : NULL;
    free(text);
    if (ev == NULL)
        return false;
    job->end_event = ev;
    job->end_result = result;
    job->end_status = status;
    job->end_reason = status == MYO_JOB_FAILED ? reason : MYO_REASON_NONE;
    memcpy(job->end_message, msg, sizeof msg);
    job->end_seq = job->next_seq++;
    job->end_at = now;
    job->end_mono = myo_log_mono_s();
    job->unsaved = true;
    job->refs++;
    job->unsaved_next = jobs->to_save;
    jobs->to_save = job;
    jobs->st.unsaved++;
    return true;
}

void myo_jobs_finish(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status status,
                     enum myo_job_reason reason, const char *message, const char *result,
                     size_t result_len)
{
    struct myo_blob *r = result != NULL ? myo_blob_new(result, result_len) : NULL;
    pthread_mutex_lock(&jobs->lock);
    if (job->lease_lost && job->status == MYO_JOB_RUNNING) {
        /* another daemon runs it now: no final event here, the store's record tells */
        if (job->in_table)
            drop_locked(jobs, job);
    } else if (job->status == MYO_JOB_RUNNING && jobs->shared && job->end_event == NULL &&
               end_locked(jobs, job, status, reason, message, r)) {
        r = NULL; /* the job's now, shown once written (flush_saves) */
    } else if (job->status == MYO_JOB_RUNNING) {
        myo_blob_unref(job->result);
        job->result = r;
        r = NULL;
        finish_locked(jobs, job, status, reason, message);
    }
    pthread_mutex_unlock(&jobs->lock);
    myo_blob_unref(r);
}

void myo_jobs_save(struct myo_jobs *jobs)
{
    flush_saves(jobs, false);
}

/* A running job goes back to the head of the queue (lock held): it was taken before anything
 * queued now. Its progress is forgotten; the run starts again from the beginning. */
static void requeue_first_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    jobs->st.by_status[MYO_JOB_RUNNING]--;
    jobs->st.by_status[MYO_JOB_QUEUED]++;
    job->status = MYO_JOB_QUEUED;
    job->iterations = 0;
    myo_blob_unref(job->progress);
    job->progress = NULL;
    job->queue_next = jobs->queue_head;
    jobs->queue_head = job;
    if (jobs->queue_tail == NULL)
        jobs->queue_tail = job;
    jobs->queue_len++;
}

bool myo_jobs_retry(struct myo_jobs *jobs, struct myo_job *job, const char *message)
{
    pthread_mutex_lock(&jobs->lock);
    if (job->status != MYO_JOB_RUNNING) {
        pthread_mutex_unlock(&jobs->lock);
        return false;
    }
    if (job->attempts >= jobs->cfg.max_attempts || job->request == NULL) {
        char msg[256];
        snprintf(msg, sizeof msg, "%s; started %d times, the limit (--max-attempts)", message,
                 job->attempts);
        finish_locked(jobs, job, MYO_JOB_FAILED, MYO_REASON_ATTEMPTS_EXHAUSTED, msg);
        pthread_mutex_unlock(&jobs->lock);
        flush_saves(jobs, false);
        return false;
    }
    jobs->st.requeued_total++;
    if (jobs->shared) {
        /* back to the store's queue, for whichever daemon claims it first */
        job->status = MYO_JOB_QUEUED;
        jobs->st.by_status[MYO_JOB_RUNNING]--;
        jobs->st.by_status[MYO_JOB_QUEUED]++;
        if (job->in_table)
            drop_locked(jobs, job);
        jobs->claim_hint = true;
    } else {
        requeue_first_locked(jobs, job);
    }
    pthread_mutex_unlock(&jobs->lock);
    if (jobs->cfg.store != NULL) {
        struct myo_error err;
        myo_error_clear(&err);
        if (myo_store_requeue(jobs->cfg.store, job->id, job->attempts, &err) != MYO_OK) {
            log_store_error("job store: cannot record a re-queue", job->id, &err);
            count_store_error(jobs);
        }
    }
    notify(jobs);
    return true;
}

bool myo_jobs_cancel_requested(struct myo_jobs *jobs, struct myo_job *job)
{
    pthread_mutex_lock(&jobs->lock);
    bool c = job->cancel_requested;
    pthread_mutex_unlock(&jobs->lock);
    return c;
}

bool myo_jobs_suspend(struct myo_jobs *jobs, struct myo_job *job)
{
    if (jobs->cfg.store == NULL)
        return false;
    pthread_mutex_lock(&jobs->lock);
    bool running = job->status == MYO_JOB_RUNNING;
    int attempts = job->attempts > 0 ? job->attempts - 1 : 0;
    if (running) {
        /* left for the next start (or, shared, for another daemon); the table stops serving
         * it with the daemon */
        job->attempts = attempts;
        requeue_first_locked(jobs, job);
        if (jobs->shared) {
            unlink_queue(jobs, job);
            if (job->in_table)
                drop_locked(jobs, job);
        }
    }
    pthread_mutex_unlock(&jobs->lock);
    if (!running)
        return true;
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_requeue(jobs->cfg.store, job->id, attempts, &err) != MYO_OK) {
        /* it stays 'running' in the store: the next start queues it again anyway, counting
         * this run as an attempt */
        log_store_error("job store: cannot record a suspended job", job->id, &err);
        count_store_error(jobs);
    }
    return true;
}

void myo_jobs_drain(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    jobs->draining = true;
    /* with a store, queued jobs stay queued there and run after the next start */
    while (jobs->cfg.store == NULL && jobs->queue_head != NULL) {
        struct myo_job *job = jobs->queue_head;
        unlink_queue(jobs, job);
        finish_locked(jobs, job, MYO_JOB_FAILED, MYO_REASON_SHUTDOWN,
                      "the daemon is shutting down: the job was never started");
    }
    pthread_mutex_unlock(&jobs->lock);
    flush_saves(jobs, false);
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
    stop_lease_thread(jobs); /* nothing runs any more: no lease to renew */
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
    /* shared: the store's queue, all daemons', counted every second and at each submit */
    out->queue_depth = jobs->shared ? (int)jobs->shared_queued : jobs->queue_len;
    out->queue_capacity = jobs->cfg.queue_size;
    double sum = 0;
    for (int i = 0; i < jobs->recent_n; i++)
        sum += jobs->recent[i];
    out->mean_solve_s = jobs->recent_n > 0 ? sum / jobs->recent_n : 0;
    pthread_mutex_unlock(&jobs->lock);
}

/* ---- recovery, retention ---- */

/* At exit: the finished jobs the store still refuses are lost now; say which. */
static void forget_unsaved(struct myo_jobs *jobs)
{
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *list = jobs->save_failed;
    jobs->save_failed = NULL;
    while (list != NULL) {
        struct myo_job *job = list;
        list = job->unsaved_next;
        struct myo_log_line l;
        /* a shared store's run whose end was never written: its lease runs out, and another
         * daemon runs it again */
        myo_log_begin(&l, MYO_LOG_ERROR,
                      job->end_event != NULL
                          ? "job store: the end of a run could not be written: the job runs "
                            "again on another daemon once its lease runs out"
                          : "job store: a finished job could not be saved and is lost");
        myo_log_str(&l, "job", job->id);
        myo_log_str(&l, "status",
                    myo_job_status_str(job->end_event != NULL ? job->end_status : job->status));
        myo_log_end(&l);
        job->unsaved = false;
        jobs->st.unsaved--;
        unref_locked(job);
    }
    pthread_mutex_unlock(&jobs->lock);
}

struct recovered {
    struct myo_job **jobs;
    int n, cap;
    bool nomem;
};

static void collect(void *user, const struct myo_store_record *r)
{
    struct recovered *rc = user;
    if (rc->nomem)
        return;
    if (rc->n == rc->cap) {
        int cap = rc->cap == 0 ? 64 : rc->cap * 2;
        struct myo_job **p = realloc(rc->jobs, (size_t)cap * sizeof *p);
        if (p == NULL) {
            rc->nomem = true;
            return;
        }
        rc->jobs = p;
        rc->cap = cap;
    }
    struct myo_job *job = job_from_record(r);
    if (job == NULL) {
        rc->nomem = true;
        return;
    }
    rc->jobs[rc->n++] = job;
}

static enum myo_status expire_round(struct myo_jobs *jobs, long *requeued, long *ended,
                                    struct myo_error *err);

enum myo_status myo_jobs_recover(struct myo_jobs *jobs, long *queued, long *requeued, long *failed,
                                 struct myo_error *err)
{
    long nq = 0, nr = 0, nf = 0;
    if (jobs->cfg.store == NULL)
        goto out;
    if (jobs->shared) {
        /* the queue stays in the store, other daemons may be running theirs: only the jobs of
         * expired leases (a daemon that died, this one before a restart among them) */
        enum myo_status st = expire_round(jobs, &nr, &nf, err);
        if (st == MYO_OK)
            st = myo_store_count_queued(jobs->cfg.store, &nq, err);
        if (st != MYO_OK)
            return st;
        nq -= nr;
        if (nq < 0)
            nq = 0;
        myo_jobs_maintain(jobs);
        goto out;
    }
    struct recovered rc = {0};
    enum myo_status st = myo_store_load_pending(jobs->cfg.store, collect, &rc, err);
    if (st == MYO_OK && rc.nomem)
        st = myo_error_set(err, MYO_E_NOMEM, "", "out of memory while loading the jobs");
    if (st != MYO_OK) {
        for (int i = 0; i < rc.n; i++)
            unref_locked(rc.jobs[i]);
        free(rc.jobs);
        return st;
    }
    for (int i = 0; i < rc.n; i++) {
        struct myo_job *job = rc.jobs[i];
        bool was_running = job->status == MYO_JOB_RUNNING;
        /* numbers up to next_seq - 1 are known; reserve the next block before any is shown */
        job->seq_reserved = job->next_seq - 1 + MYO_STORE_SEQ_BLOCK;
        struct myo_error e2;
        myo_error_clear(&e2);
        if (myo_store_reserve(jobs->cfg.store, job->id, job->seq_reserved, &e2) != MYO_OK)
            return myo_error_set(err, MYO_E_INTERNAL, "", "%s", e2.message);
        if (was_running && !job->cancel_requested && job->attempts < jobs->cfg.max_attempts &&
            myo_store_requeue(jobs->cfg.store, job->id, job->attempts, &e2) != MYO_OK)
            return myo_error_set(err, MYO_E_INTERNAL, "", "%s", e2.message);
        pthread_mutex_lock(&jobs->lock);
        link_hash(jobs, job); /* the table takes the record's reference */
        job->status = MYO_JOB_QUEUED;
        jobs->st.by_status[MYO_JOB_QUEUED]++;
        if (was_running && job->cancel_requested) {
            finish_locked(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE,
                          "cancelled: the daemon stopped while the cancel was under way");
            nf++;
        } else if (was_running && job->attempts >= jobs->cfg.max_attempts) {
            char msg[200];
            snprintf(msg, sizeof msg,
                     "the daemon stopped during the solve; started %d times, the limit "
                     "(--max-attempts)",
                     job->attempts);
            finish_locked(jobs, job, MYO_JOB_FAILED, MYO_REASON_ATTEMPTS_EXHAUSTED, msg);
            nf++;
        } else {
            queue_tail_locked(jobs, job);
            if (was_running) {
                jobs->st.requeued_total++;
                nr++;
            } else {
                nq++;
            }
        }
        pthread_mutex_unlock(&jobs->lock);
        flush_saves(jobs, false);
    }
    free(rc.jobs);
    myo_jobs_maintain(jobs);
out:
    if (queued != NULL)
        *queued = nq;
    if (requeued != NULL)
        *requeued = nr;
    if (failed != NULL)
        *failed = nf;
    if (nq + nr > 0)
        notify(jobs);
    return MYO_OK;
}

/* A job retention deleted from the store: out of the table too, if cached there. */
static void forget(void *user, const char *id)
{
    struct myo_jobs *jobs = user;
    pthread_mutex_lock(&jobs->lock);
    struct myo_job *job = lookup_locked(jobs, id);
    if (job != NULL && is_final(job->status) && !job->unsaved)
        forget_locked(jobs, job);
    jobs->st.pruned_total++;
    pthread_mutex_unlock(&jobs->lock);
}

/* A finished job out of the finished FIFO and the table (lock held; saved, in the table). */
static void forget_locked(struct myo_jobs *jobs, struct myo_job *job)
{
    {
        struct myo_job **p = &jobs->done_head, *prev = NULL;
        while (*p != NULL && *p != job) {
            prev = *p;
            p = &(*p)->done_next;
        }
        if (*p == job) {
            *p = job->done_next;
            if (jobs->done_tail == job)
                jobs->done_tail = prev;
            jobs->done_len--;
            jobs->done_bytes -= job->cached_bytes;
            jobs->st.by_status[job->status]--;
            unlink_hash(jobs, job);
            unref_locked(job);
        }
    }
}

void myo_jobs_maintain(struct myo_jobs *jobs)
{
    if (jobs->cfg.store == NULL)
        return;
    flush_saves(jobs, true);
    long n = 0;
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_prune(jobs->cfg.store, myo_log_wall_s(), jobs->cfg.retain_s,
                        jobs->cfg.retain_jobs, forget, jobs, &n, &err) != MYO_OK) {
        log_store_error("job store: retention failed", NULL, &err);
        count_store_error(jobs);
    } else if (n > 0) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "retention: finished jobs deleted");
        myo_log_int(&l, "jobs", n);
        myo_log_end(&l);
    }
}

/* ---- the shared store: claims by id, leases, expiry (DESIGN) ---- */

/* Makes room in the table for a job of this id claimed from the store (lock held): a run of
 * it here whose lease was lost leaves the table unwritten, a finished copy is forgotten. */
static void replace_locked(struct myo_jobs *jobs, const char *id)
{
    struct myo_job *old = lookup_locked(jobs, id);
    if (old == NULL)
        return;
    if (!is_final(old->status)) {
        old->lease_lost = true;
        old->cancel_requested = true;
        drop_locked(jobs, old);
    } else if (!old->unsaved) {
        forget_locked(jobs, old);
    }
}

static enum myo_cancel cancel_shared(struct myo_jobs *jobs, struct myo_job *snap)
{
    /* queued: claimed by its id, to be ended here (one final write, under this lease) */
    struct myo_job *job = claim_shared(jobs, snap->id, 0, NULL);
    if (job != NULL) {
        pthread_mutex_lock(&jobs->lock);
        jobs->st.by_status[job->status]--;
        job->status = MYO_JOB_QUEUED;
        jobs->st.by_status[MYO_JOB_QUEUED]++;
        job->cancel_requested = true;
        finish_locked(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE, "cancelled while queued");
        pthread_mutex_unlock(&jobs->lock);
        flush_saves(jobs, false);
        return MYO_CANCEL_DONE;
    }
    /* running on another daemon (or finished): the store's flag, which its lease renewal
     * reads within MYO_JOBS_RENEW_S */
    refresh_snapshot(jobs, snap);
    pthread_mutex_lock(&jobs->lock);
    enum myo_job_status st = snap->status;
    bool already = snap->cancel_requested;
    pthread_mutex_unlock(&jobs->lock);
    if (st == MYO_JOB_CANCELLED || (!is_final(st) && already))
        return MYO_CANCEL_ALREADY;
    if (is_final(st))
        return MYO_CANCEL_FINISHED;
    struct myo_error err;
    myo_error_clear(&err);
    if (myo_store_cancel(jobs->cfg.store, snap->id, &err) != MYO_OK) {
        log_store_error("job store: cannot record a cancel", snap->id, &err);
        count_store_error(jobs);
    }
    pthread_mutex_lock(&jobs->lock);
    snap->cancel_requested = true;
    pthread_mutex_unlock(&jobs->lock);
    return MYO_CANCEL_REQUESTED;
}

/* Ends the jobs that expire() leased to this daemon because they may not run again: cancelled
 * when a cancel was pending, else failed (attempts exhausted). Returns how many. */
static long end_taken(struct myo_jobs *jobs, struct recovered *rc)
{
    for (int i = 0; i < rc->n; i++) {
        struct myo_job *job = rc->jobs[i];
        pthread_mutex_lock(&jobs->lock);
        replace_locked(jobs, job->id);
        link_hash(jobs, job); /* the table takes the record's reference */
        job->status = MYO_JOB_QUEUED;
        jobs->st.by_status[MYO_JOB_QUEUED]++;
        if (job->cancel_requested) {
            finish_locked(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE,
                          "cancelled: its daemon stopped while the cancel was under way");
        } else {
            char msg[200];
            snprintf(msg, sizeof msg,
                     "its daemon stopped renewing the lease during the solve; started %d times, "
                     "the limit (--max-attempts)",
                     job->attempts);
            finish_locked(jobs, job, MYO_JOB_FAILED, MYO_REASON_ATTEMPTS_EXHAUSTED, msg);
        }
        pthread_mutex_unlock(&jobs->lock);
        flush_saves(jobs, false);
    }
    long n = rc->n;
    free(rc->jobs);
    return n;
}

/* Expired leases of every daemon: queued again or ended (see myo_store_expire). */
static enum myo_status expire_round(struct myo_jobs *jobs, long *requeued, long *ended,
                                    struct myo_error *err)
{
    struct recovered rc = {0};
    enum myo_status st = myo_store_expire(jobs->cfg.store, jobs->daemon_id, jobs->cfg.lease_s,
                                          jobs->cfg.max_attempts, collect, &rc, requeued, err);
    if (st == MYO_OK && rc.nomem)
        st = myo_error_set(err, MYO_E_NOMEM, "", "out of memory while ending expired jobs");
    *ended = end_taken(jobs, &rc);
    if (*requeued > 0) {
        pthread_mutex_lock(&jobs->lock);
        jobs->claim_hint = true;
        jobs->st.requeued_total += *requeued;
        pthread_mutex_unlock(&jobs->lock);
        notify(jobs);
    }
    return st;
}

/* A failed store call of the lease thread (or a claim): counted always, logged only while the
 * store is not known to be down, so that an outage does not log every second. */
static void lease_error(struct myo_jobs *jobs, const char *msg, const char *id,
                        const struct myo_error *err)
{
    pthread_mutex_lock(&jobs->lock);
    bool quiet = jobs->store_down;
    jobs->store_down = true;
    jobs->st.store_errors_total++;
    pthread_mutex_unlock(&jobs->lock);
    if (!quiet)
        log_store_error(msg, id, err);
}

struct renewal {
    char (*ids)[MYO_JOB_ID_LEN + 1];
    bool *held, *cancel;
    int n;
};

static void on_renewed(void *user, const char *id, bool cancel_requested)
{
    struct renewal *r = user;
    for (int i = 0; i < r->n; i++)
        if (strcmp(r->ids[i], id) == 0) {
            r->held[i] = true;
            r->cancel[i] = cancel_requested;
        }
}

/* Renews the leases of this daemon's running jobs; a cancel asked for on another daemon is
 * passed on here, and a job whose lease went elsewhere is stopped (it ends unwritten). */
static void renew_round(struct myo_jobs *jobs)
{
    struct renewal r = {0};
    int cap = 0;
    /* the jobs judged are those running before the renewal: a claim after it is not */
    pthread_mutex_lock(&jobs->lock);
    for (int b = 0; b < HASH_BUCKETS; b++)
        for (struct myo_job *job = jobs->buckets[b]; job != NULL; job = job->hash_next) {
            if (job->status != MYO_JOB_RUNNING || job->lease_lost)
                continue;
            if (r.n == cap) {
                cap = cap == 0 ? 16 : cap * 2;
                void *p = realloc(r.ids, (size_t)cap * sizeof *r.ids);
                if (p == NULL)
                    break;
                r.ids = p;
            }
            memcpy(r.ids[r.n++], job->id, MYO_JOB_ID_LEN + 1);
        }
    pthread_mutex_unlock(&jobs->lock);
    r.held = calloc((size_t)(r.n > 0 ? r.n : 1), sizeof *r.held);
    r.cancel = calloc((size_t)(r.n > 0 ? r.n : 1), sizeof *r.cancel);
    struct myo_error err;
    myo_error_clear(&err);
    bool wake = false, back = false;
    if (r.held == NULL || r.cancel == NULL) {
        /* out of memory: the leases are renewed next time */
    } else if (myo_store_renew(jobs->cfg.store, jobs->daemon_id, jobs->cfg.lease_s, on_renewed, &r,
                               &err) != MYO_OK) {
        lease_error(jobs,
                    "job store: cannot renew the leases (retried every second; logged once "
                    "until it works again)",
                    NULL, &err);
    } else {
        pthread_mutex_lock(&jobs->lock);
        back = jobs->store_down;
        jobs->store_down = false;
        for (int i = 0; i < r.n; i++) {
            struct myo_job *job = lookup_locked(jobs, r.ids[i]);
            if (job == NULL || job->status != MYO_JOB_RUNNING)
                continue;
            if (!r.held[i]) {
                job->lease_lost = true;
                struct myo_log_line l;
                myo_log_begin(&l, MYO_LOG_WARN,
                              "lease lost: the job went to another daemon; its run here stops");
                myo_log_str(&l, "job", job->id);
                myo_log_end(&l);
            }
            if ((!r.held[i] || r.cancel[i]) && !job->cancel_requested) {
                job->cancel_requested = true;
                wake = true;
            }
        }
        pthread_mutex_unlock(&jobs->lock);
    }
    free(r.ids);
    free(r.held);
    free(r.cancel);
    if (wake)
        notify(jobs);
    if (back) {
        /* the results kept in memory meanwhile go to the store now, not at the next
         * maintenance: until then the other daemons see those jobs running */
        myo_log(MYO_LOG_INFO, "job store: leases renewed again");
        flush_saves(jobs, true);
    }
}

/* Writes the progress of this daemon's running jobs, and their iteration events logged since
 * the last time, to the store, for the other daemons to show and stream (lease thread). */
static void publish_round(struct myo_jobs *jobs)
{
    for (;;) {
        /* one job at a time: the next one with something new */
        struct myo_job *job = NULL;
        pthread_mutex_lock(&jobs->lock);
        for (int b = 0; b < HASH_BUCKETS && job == NULL; b++)
            for (struct myo_job *j = jobs->buckets[b]; j != NULL && job == NULL; j = j->hash_next)
                if (j->status == MYO_JOB_RUNNING && !j->lease_lost &&
                    (j->iterations != j->published_iterations ||
                     (j->n_log > 0 && j->log[j->n_log - 1].seq > j->published_seq)))
                    job = j;
        struct myo_store_event *ev = NULL;
        struct myo_blob **refs = NULL;
        struct myo_blob *progress = NULL;
        int n = 0;
        long iterations = 0;
        uint64_t last = 0;
        if (job != NULL) {
            job->refs++;
            iterations = job->iterations;
            job->published_iterations = iterations; /* also when the write fails: next time */
            progress = myo_blob_ref(job->progress);
            ev = calloc((size_t)job->n_log + 1, sizeof *ev);
            refs = calloc((size_t)job->n_log + 1, sizeof *refs);
            last = job->published_seq;
            for (int i = 0; ev != NULL && refs != NULL && i < job->n_log; i++) {
                const struct slot *sl = &job->log[i];
                if (sl->seq <= job->published_seq)
                    continue;
                refs[n] = myo_blob_ref(sl->json);
                ev[n++] =
                    (struct myo_store_event){sl->seq, sl->type, sl->json->text, sl->json->len};
                last = sl->seq;
            }
        }
        pthread_mutex_unlock(&jobs->lock);
        if (job == NULL)
            return;
        struct myo_store_record r = {
            .iterations = iterations,
            .progress = progress != NULL ? progress->text : NULL,
            .progress_len = progress != NULL ? progress->len : 0,
            .events = ev,
            .n_events = ev != NULL && refs != NULL ? n : 0,
        };
        memcpy(r.id, job->id, sizeof r.id);
        struct myo_error err;
        myo_error_clear(&err);
        bool lost = false;
        enum myo_status st = myo_store_progress(jobs->cfg.store, jobs->daemon_id, &r, &lost, &err);
        if (st != MYO_OK)
            lease_error(jobs, "job store: cannot record the progress of a job", job->id, &err);
        pthread_mutex_lock(&jobs->lock);
        /* lost: nothing more to publish (its end is not written either) */
        if (st == MYO_OK && last > job->published_seq)
            job->published_seq = last;
        unref_locked(job);
        pthread_mutex_unlock(&jobs->lock);
        for (int i = 0; refs != NULL && i < n; i++)
            myo_blob_unref(refs[i]);
        free(refs);
        free(ev);
        myo_blob_unref(progress);
        if (st != MYO_OK || ev == NULL || refs == NULL)
            return; /* the store is away (or out of memory): the next round tries again */
    }
}

/* The lease thread of a shared store: every MYO_JOBS_RENEW_S it renews this daemon's leases
 * and puts back the jobs of expired ones; in between it waits for a NOTIFY of the queue and
 * wakes the pool, which then claims. */
static void *lease_main(void *arg)
{
    struct myo_jobs *jobs = arg;
    double next = 0;
    for (;;) {
        pthread_mutex_lock(&jobs->lock);
        bool quit = jobs->quit;
        pthread_mutex_unlock(&jobs->lock);
        if (quit)
            break;
        if (myo_log_mono_s() >= next) {
            renew_round(jobs);
            publish_round(jobs);
            long queued = 0;
            struct myo_error qe;
            myo_error_clear(&qe);
            if (myo_store_count_queued(jobs->cfg.store, &queued, &qe) == MYO_OK) {
                pthread_mutex_lock(&jobs->lock);
                jobs->shared_queued = queued; /* for /metrics */
                pthread_mutex_unlock(&jobs->lock);
            }
            long nr = 0, nf = 0;
            struct myo_error err;
            myo_error_clear(&err);
            if (expire_round(jobs, &nr, &nf, &err) != MYO_OK) {
                lease_error(jobs, "job store: cannot look for expired leases", NULL, &err);
            } else if (nr + nf > 0) {
                struct myo_log_line l;
                myo_log_begin(&l, MYO_LOG_WARN, "leases expired: jobs of a daemon gone silent");
                myo_log_int(&l, "requeued", nr);
                myo_log_int(&l, "failed", nf);
                myo_log_end(&l);
            }
            next = myo_log_mono_s() + MYO_JOBS_RENEW_S;
        }
        double wait = next - myo_log_mono_s();
        wait = wait < 0 ? 0 : wait > WAIT_SLICE_S ? WAIT_SLICE_S : wait;
        struct myo_error err;
        myo_error_clear(&err);
        int got = myo_store_wait(jobs->cfg.store, wait, &err);
        pthread_mutex_lock(&jobs->lock);
        bool was_ok = jobs->listen_ok;
        jobs->listen_ok = got >= 0;
        if (got > 0)
            jobs->claim_hint = true;
        pthread_mutex_unlock(&jobs->lock);
        if (got < 0 && was_ok)
            log_store_error("job store: LISTEN failed (polling every 2 s meanwhile)", NULL, &err);
        if (got > 0)
            notify(jobs);
        if (got < 0)
            usleep((useconds_t)(wait * 1e6));
    }
    return NULL;
}
