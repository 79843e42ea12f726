/* src/store/job.h — the vocabulary of a job: its id, statuses, failure reasons, event types.
 *
 * The words the job table (jobs.c) and every store backend (store.h) share, so that neither
 * includes the other: a job's state is written to the store and read back in these terms.
 * Strings from *_str() are static; nothing here keeps a pointer after returning.
 */
#ifndef MYO_STORE_JOB_H
#define MYO_STORE_JOB_H

#include <stdbool.h>

#define MYO_JOB_ID_LEN 32 /* lowercase hex of 128 random bits */

/** Whether text is a well-formed job id (MYO_JOB_ID_LEN lowercase hex digits). */
bool myo_job_id_valid(const char *text);

enum myo_job_status {
    MYO_JOB_QUEUED = 0,
    MYO_JOB_RUNNING,
    MYO_JOB_SUCCEEDED,
    MYO_JOB_FAILED,
    MYO_JOB_CANCELLED,
};
#define MYO_JOB_STATUS_COUNT 5
const char *myo_job_status_str(enum myo_job_status status);

/** Why a job failed. */
enum myo_job_reason {
    MYO_REASON_NONE = 0,
    MYO_REASON_TIME_LIMIT,         /* the solve ran out of its time limit (or was killed past it) */
    MYO_REASON_SOLVER_ERROR,       /* the optimizer failed (solver.status "error") or no result */
    MYO_REASON_WORKER_CRASHED,     /* the worker process died during the job */
    MYO_REASON_SHUTDOWN,           /* the daemon stopped before the job could finish */
    MYO_REASON_INTERNAL,           /* a fault of the daemon (out of memory, a broken pipe) */
    MYO_REASON_ATTEMPTS_EXHAUSTED, /* started max_attempts times, each ended by a crash */
};
#define MYO_REASON_COUNT (MYO_REASON_ATTEMPTS_EXHAUSTED + 1)
const char *myo_job_reason_str(enum myo_job_reason reason);

enum myo_event_type {
    MYO_EVENT_QUEUED = 0,
    MYO_EVENT_STARTED,
    MYO_EVENT_ITERATION,
    /* a sweep's (src/jobs/sweeps.c): a variant's child job started, its progress, its end.
     * Before the final types: a type >= MYO_EVENT_RESULT ends the stream. The store keeps
     * types by name, so the numbers may change. */
    MYO_EVENT_VARIANT_STARTED,
    MYO_EVENT_VARIANT_PROGRESS,
    MYO_EVENT_VARIANT_FINISHED,
    MYO_EVENT_RESULT,
    MYO_EVENT_FAILED,
    MYO_EVENT_CANCELLED,
};
const char *myo_event_type_str(enum myo_event_type type);

#endif
