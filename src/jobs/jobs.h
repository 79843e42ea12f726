/* src/jobs/jobs.h — the job table: every job's state, its event log and the queue.
 *
 * Ownership: struct myo_jobs owns every job. A struct myo_job pointer handed out by
 * myo_jobs_submit(), myo_jobs_find() or myo_jobs_take() carries a reference that the caller
 * returns with myo_jobs_unref(); the job stays valid (though it may leave the table) until
 * then. A struct myo_blob is immutable, reference-counted text: whoever receives one (an
 * event, a view) releases it with myo_blob_unref(). Strings from *_str() are static.
 * Every function is thread-safe.
 */
#ifndef MYO_JOBS_JOBS_H
#define MYO_JOBS_JOBS_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "store/job.h"
#include "myoshare/status.h"

struct myo_blob {
    atomic_int refs;
    size_t len;
    const char *text;        /* len bytes; NUL-terminated but in a slice */
    struct myo_blob *parent; /* a slice's: the blob whose text it shows (a reference) */
    char data[];
};
/** A blob holding a copy of len bytes of text; NULL when out of memory. */
struct myo_blob *myo_blob_new(const char *text, size_t len);
/** A blob showing len bytes of parent's text from off (not NUL-terminated), sharing its
 *  memory (it holds a reference to parent); NULL when out of memory. */
struct myo_blob *myo_blob_slice(struct myo_blob *parent, size_t off, size_t len);
struct myo_blob *myo_blob_ref(struct myo_blob *blob);
void myo_blob_unref(struct myo_blob *blob); /* NULL is fine */

struct myo_store;

struct myo_jobs_config {
    int queue_size;   /* queued jobs at most; a submit beyond is refused */
    int max_finished; /* finished jobs cached in memory; beyond, the oldest is dropped from
                         memory (and read back from the store when asked for) */
    int max_events;   /* iteration events kept per job; beyond, the log is thinned */
    /* durability (store.h); all optional: without a store, jobs live in memory only and
     * idempotency keys are not enforced */
    struct myo_store *store; /* borrowed: must outlive the table */
    int max_attempts;        /* starts of a job whose worker or daemon died; 0: 3 */
    double retain_s;         /* finished jobs older than this are deleted; 0: 7 days */
    long retain_jobs;        /* finished jobs in the store at most; 0: 10000 */
    /* the finished jobs cached in memory hold at most this many bytes of results and events
     * (beyond, the oldest are dropped from memory as beyond max_finished); 0: no bound */
    size_t max_finished_bytes;
    /* a shared store (myo_store_shared(): several daemons on one PostgreSQL database): the
     * lease of a running job, renewed every MYO_JOBS_RENEW_S; 0: 15 s */
    double lease_s;
};
#define MYO_JOBS_RENEW_S 1.0      /* leases renewed, cancels and progress exchanged, this often */
#define MYO_JOBS_CLAIM_POLL_S 2.0 /* the store is asked for work this often without a NOTIFY */

/* Solve-time histogram bounds in seconds (the last bucket is +Inf). */
#define MYO_SOLVE_BUCKETS 14
extern const double myo_solve_bucket_le[MYO_SOLVE_BUCKETS];

struct myo_jobs_stats {
    long by_status[MYO_JOB_STATUS_COUNT]; /* jobs in the table now */
    long submitted_total;
    long finished_total[MYO_JOB_STATUS_COUNT]; /* succeeded, failed, cancelled only */
    long failed_by_reason[MYO_REASON_COUNT];
    long requeued_total;     /* runs ended by a crash and queued again */
    long store_errors_total; /* failed writes to the store */
    long unsaved;            /* finished jobs whose final state is not in the store yet */
    long pruned_total;       /* finished jobs deleted by retention */
    long rejected_full_total, rejected_draining_total;
    long evicted_total;
    int queue_depth, queue_capacity;
    /* time from started to finished of every job that ran */
    long solve_count;
    double solve_sum_s;
    long solve_buckets[MYO_SOLVE_BUCKETS + 1]; /* cumulative counts, Prometheus style */
    double mean_solve_s;                       /* over the last 64 finished jobs, 0 if none */
};

struct myo_jobs;
struct myo_job;

enum myo_status myo_jobs_new(const struct myo_jobs_config *cfg, struct myo_jobs **out);
/** Frees the table; every reference must have been returned. */
void myo_jobs_free(struct myo_jobs *jobs);
/** This daemon's id in a shared store (random, new at every start), or NULL without one. */
const char *myo_jobs_daemon_id(const struct myo_jobs *jobs);

/** fn(user) is called, without the table lock, whenever the pool has something to do: a job
 *  was queued or a cancel requested. */
void myo_jobs_set_notify(struct myo_jobs *jobs, void (*fn)(void *user), void *user);

enum myo_submit {
    MYO_SUBMIT_OK = 0,
    MYO_SUBMIT_FULL,
    MYO_SUBMIT_DRAINING,
    MYO_SUBMIT_NOMEM,
    MYO_SUBMIT_EXISTS,   /* the owner's idempotency key names a job of the same request: *out */
    MYO_SUBMIT_CONFLICT, /* the owner's idempotency key names a job of another request */
    MYO_SUBMIT_STORE,    /* the store could not commit the job: nothing was accepted */
};

/** Queues a job for request (copied: the canonical request JSON a worker will decode) with
 *  the time limit it will run under, for owner ("" without access control; stored) and with
 *  an idempotency key (NULL: none) unique per owner. With a store, the job is committed to it
 *  before it is queued. On MYO_SUBMIT_OK and MYO_SUBMIT_EXISTS *out is a new reference. */
enum myo_submit myo_jobs_submit(struct myo_jobs *jobs, const char *request, size_t len,
                                double time_limit_s, const char *owner, const char *idem_key,
                                struct myo_job **out);

/** Loads the store's unfinished jobs at start, before the pool runs: queued jobs are queued
 *  again in their order; running ones (the daemon died under them) are queued again, or
 *  failed with reason attempts_exhausted after max_attempts starts, or cancelled when a
 *  cancel was pending. The counts go to *queued, *requeued, *failed (any may be NULL). */
enum myo_status myo_jobs_recover(struct myo_jobs *jobs, long *queued, long *requeued, long *failed,
                                 struct myo_error *err);
/** Periodic work: retries writing the final state of finished jobs the store refused, and
 *  applies retention to the store (and forgets the deleted jobs). */
void myo_jobs_maintain(struct myo_jobs *jobs);

/** The job with this id, as a new reference, or NULL. */
struct myo_job *myo_jobs_find(struct myo_jobs *jobs, const char *id);
/** The same for owner's jobs only: another owner's job is NULL, found by the same path as one
 *  that does not exist (with a store, both are looked for there), so that the time taken does
 *  not tell them apart; the owners are compared in constant time. */
struct myo_job *myo_jobs_find_owned(struct myo_jobs *jobs, const char *id, const char *owner);
void myo_jobs_unref(struct myo_jobs *jobs, struct myo_job *job);
/** The job's id: immutable, valid while the reference is held. */
const char *myo_job_id(const struct myo_job *job);
/** The job's owner ("" without access control): immutable, valid while the reference is held. */
const char *myo_job_owner(const struct myo_job *job);

enum myo_cancel {
    MYO_CANCEL_DONE = 0,  /* it was queued: cancelled now */
    MYO_CANCEL_REQUESTED, /* it is running: the worker stops at its next iteration */
    MYO_CANCEL_ALREADY,   /* cancelled, or a cancel is already under way */
    MYO_CANCEL_FINISHED,  /* it succeeded or failed: nothing to cancel */
};
enum myo_cancel myo_jobs_cancel(struct myo_jobs *jobs, struct myo_job *job);

/** A consistent copy of a job's state. */
struct myo_job_view {
    char id[MYO_JOB_ID_LEN + 1];
    enum myo_job_status status;
    enum myo_job_reason reason;
    char message[256];  /* why it failed, in words ("" otherwise) */
    double created_at;  /* seconds since the epoch */
    double started_at;  /* 0 when not started */
    double finished_at; /* 0 when not finished */
    double time_limit_s;
    int attempts; /* times started */
    bool cancel_requested;
    uint64_t last_seq;         /* sequence number of its latest event */
    int iterations;            /* progress records received */
    struct myo_blob *progress; /* the latest progress object, or NULL */
    struct myo_blob *result;   /* the result JSON when one was produced, or NULL */
};
void myo_jobs_view(struct myo_jobs *jobs, struct myo_job *job, struct myo_job_view *view);

/** One job of an owner's listing (GET /v1/jobs, issue #20). */
struct myo_job_summary {
    char id[MYO_JOB_ID_LEN + 1];
    enum myo_job_status status;
    double created_at, started_at, finished_at; /* seconds since the epoch; 0: not yet */
};
/** The owner's jobs, newest first, at most max, into out (max entries): as the store has
 *  them, with the state of the job table for those it holds (newer while a save is pending).
 *  Their count; -1 when the store cannot be read (logged); 0 without a store. */
long myo_jobs_list_owned(struct myo_jobs *jobs, const char *owner, struct myo_job_summary *out,
                         long max);
void myo_job_view_deinit(struct myo_job_view *view);

/** One entry of a job's event log: the JSON object of the event (without a newline). */
struct myo_event {
    uint64_t seq;
    enum myo_event_type type;
    bool final; /* result, failed or cancelled: nothing follows */
    struct myo_blob *json;
};

/** The first event after sequence number `after`, waiting up to timeout_s for it. Returns 1
 *  with *event filled (its json is a new reference), 0 when the wait timed out, -1 when the
 *  job is finished and nothing follows `after` (the end of the stream), -2 when the table is
 *  stopping. */
int myo_jobs_next_event(struct myo_jobs *jobs, struct myo_job *job, uint64_t after,
                        double timeout_s, struct myo_event *event);

/* ---- the pool's side ---- */

/** The oldest queued job, now running, as a new reference; NULL when none is queued.
 *  *request is the request text (a reference), *serial a number unique to this run. */
struct myo_job *myo_jobs_take(struct myo_jobs *jobs, struct myo_blob **request,
                              double *time_limit_s, uint64_t *serial);
/** Who runs sweeps (sweeps.h): a job myo_jobs_take() finds whose request is a sweep's plan
 *  (myo_sweep_plan_is()) is started (status running, its start stored) and handed to
 *  fn(user, job, plan), which takes the job's reference and the plan's, instead of being
 *  returned to the pool. Set before the pool starts; NULL (the default): returned as any job. */
void myo_jobs_set_sweeps(struct myo_jobs *jobs,
                         void (*fn)(void *user, struct myo_job *job, struct myo_blob *plan),
                         void *user);
/** fn(user) is called whenever a job of this daemon's table starts (myo_jobs_take()),
 *  reaches its final state or has its cancel requested while running, with the table lock held: fn
 * must not call the table (it may take a lock of its own that is never held while calling the
 * table, and signal). The sweeps' runner's wake-up (sweeps.c). Set before the pool starts; NULL:
 * none. */
void myo_jobs_set_watch(struct myo_jobs *jobs, void (*fn)(void *user), void *user);
/** Appends an event of type (a sweep's MYO_EVENT_VARIANT_*) to a running job's log: json is a
 *  non-empty object whose members follow "seq", "type" and "job". Never thinned. */
void myo_jobs_append_event(struct myo_jobs *jobs, struct myo_job *job, enum myo_event_type type,
                           const char *json, size_t len);
/** One progress record (a JSON object) of a running job. */
void myo_jobs_progress(struct myo_jobs *jobs, struct myo_job *job, const char *json, size_t len);
/** Ends a running job: status is SUCCEEDED, FAILED (with reason and message) or CANCELLED;
 *  result (may be NULL) is the result JSON, copied. Appends the final event. */
void myo_jobs_finish(struct myo_jobs *jobs, struct myo_job *job, enum myo_job_status status,
                     enum myo_job_reason reason, const char *message, const char *result,
                     size_t result_len);
/** A running job's worker died (message says how): the job is queued again, at the head of
 *  the queue, and true returned; after max_attempts starts it fails instead (reason
 *  attempts_exhausted, with message) and false is returned. The caller's reference stays. */
bool myo_jobs_retry(struct myo_jobs *jobs, struct myo_job *job, const char *message);
/** Writes the jobs myo_jobs_finish() ended to the store (a commit each). Separate, so that the
 *  pool can mark its worker idle first; what is not written here is by myo_jobs_maintain()
 *  or at myo_jobs_free(). */
void myo_jobs_save(struct myo_jobs *jobs);
/** The daemon stops before a running job finished (the drain's grace ran out): with a store,
 *  the job is queued again there for the next start, that run not counted as an attempt, and
 *  true returned; without one false (the caller fails it). The caller's reference stays. */
bool myo_jobs_suspend(struct myo_jobs *jobs, struct myo_job *job);
bool myo_jobs_cancel_requested(struct myo_jobs *jobs, struct myo_job *job);

/** Refuses new submissions from now on. Without a store, fails every queued job (reason
 *  shutdown); with one, the queued jobs stay queued in the store for the next start. */
void myo_jobs_drain(struct myo_jobs *jobs);
/** Wakes every stream waiting for events: they end (-2) once their log is read. With a
 *  shared store it also ends the lease thread: call it after the pool drained, before the
 *  pool stops (the thread wakes the pool). */
void myo_jobs_stop(struct myo_jobs *jobs);
bool myo_jobs_draining(struct myo_jobs *jobs);

void myo_jobs_stats(struct myo_jobs *jobs, struct myo_jobs_stats *stats);

#endif
