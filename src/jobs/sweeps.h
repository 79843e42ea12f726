/* src/jobs/sweeps.h — the sweeps' runner: a sweep is a job whose variants are child jobs.
 *
 * Ownership: struct myo_sweeps borrows the job table (which must outlive it) and owns the
 * sweeps it runs: their jobs' references, taken from myo_jobs_take() (myo_jobs_set_sweeps),
 * are returned when a sweep ends or at myo_sweeps_stop(). Every function is thread-safe.
 */
#ifndef MYO_JOBS_SWEEPS_H
#define MYO_JOBS_SWEEPS_H

#include "jobs.h"
#include "myoshare/status.h"

struct myo_sweeps_config {
    /* unfinished child jobs of one sweep at most (queued or running): the rest are submitted
     * as these end, so that a sweep neither fills the queue nor starves other jobs; 0: 4 */
    int window;
    /* variant_progress events of one sweep at most; beyond, only starts and ends; 0: 1000 */
    int max_progress_events;
    /* the children are looked at whenever a job starts, ends or is to be cancelled, and this
     * often besides (s):
     * their progress, and the children of a shared store run by another daemon; 0: 0.2 */
    double poll_s;
};

struct myo_sweeps;

/** Starts the runner and registers it with jobs (myo_jobs_set_sweeps): call before the pool
 *  starts, so that a recovered sweep is never given to a worker. */
enum myo_status myo_sweeps_new(struct myo_jobs *jobs, const struct myo_sweeps_config *cfg,
                               struct myo_sweeps **out);
/** Ends the runner (after the pool drained): every sweep still running is suspended, queued
 *  again in the store for the next start (myo_jobs_suspend), or without a store failed with
 *  reason shutdown and the rows it has. Then no sweep is taken any more. */
void myo_sweeps_stop(struct myo_sweeps *sweeps);
/** Frees the runner (stopped first if it was not); NULL is fine. */
void myo_sweeps_free(struct myo_sweeps *sweeps);

#endif
