/* src/jobs/pool.h — the worker pool: N worker processes and the thread that supervises them.
 *
 * Ownership: the pool borrows the job table (which must outlive it) and owns its worker
 * processes, their pipes and its supervisor thread; myo_pool_stop() ends and reaps them all.
 * The configuration is copied. Every function is thread-safe.
 */
#ifndef MYO_JOBS_POOL_H
#define MYO_JOBS_POOL_H

#include "jobs.h"
#include "myoshare/status.h"

#define MYO_POOL_WORKERS_MAX 256

struct myo_pool_config {
    int workers;         /* processes, each solving one job at a time */
    double kill_grace_s; /* SIGKILL a worker this long past its job's time limit, or this long
                            after a cancel it did not act on */
    const char *exe;     /* the daemon binary, re-executed with worker_argv */
    const char *const *worker_argv; /* argv of a worker (argv[0] first, NULL-terminated) */
};

enum myo_restart_reason {
    MYO_RESTART_CRASH = 0,  /* it died on its own (signal, exit) */
    MYO_RESTART_TIME_LIMIT, /* killed past its job's time limit */
    MYO_RESTART_CANCEL,     /* killed for ignoring a cancel */
    MYO_RESTART_PROTOCOL,   /* killed for a malformed frame */
    MYO_RESTART_SHUTDOWN,   /* killed at the end of the drain grace */
};
#define MYO_RESTART_REASONS 5
const char *myo_restart_reason_str(enum myo_restart_reason reason);

struct myo_pool_stats {
    int configured;
    int alive; /* processes that exist */
    int ready; /* alive and said hello: idle or busy */
    int busy;  /* running a job */
    long spawned_total;
    long restarts_total[MYO_RESTART_REASONS];
};

struct myo_pool;

/** Starts the supervisor, which spawns the workers (asynchronously: readiness comes when they
 *  say hello). */
enum myo_status myo_pool_start(const struct myo_pool_config *cfg, struct myo_jobs *jobs,
                               struct myo_pool **out, struct myo_error *err);
void myo_pool_stats(struct myo_pool *pool, struct myo_pool_stats *stats);
/** Asks the supervisor to look at the job table now (a job was queued, a cancel asked for). */
void myo_pool_wake(void *pool);
/** Waits until no worker is busy, at most grace_s; then kills the workers still busy, whose
 *  jobs are left queued in the store for the next start (myo_jobs_suspend; without a store
 *  they fail with reason shutdown), and returns once those are reaped. No job is dispatched
 *  after this is called. */
void myo_pool_drain(struct myo_pool *pool, double grace_s);
/** Stops the supervisor, closes the workers' pipes (they exit), reaps them and frees the pool.
 *  A job still running is failed with reason shutdown. NULL is fine. */
void myo_pool_stop(struct myo_pool *pool);

#endif
