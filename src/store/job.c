/* src/store/job.c — the names of a job's statuses, reasons and events, and its ids (see
 * job.h). Stateless: const tables only. */
#include "job.h"

#include <stddef.h>

static const char *const status_names[] = {"queued", "running", "succeeded", "failed", "cancelled"};
static const char *const reason_names[] = {
    "none",     "time_limit", "solver_error",      "worker_crashed",
    "shutdown", "internal",   "attempts_exhausted"};
static const char *const event_names[] = {"queued",          "started",          "iteration",
                                          "variant_started", "variant_progress", "variant_finished",
                                          "result",          "failed",           "cancelled"};

const char *myo_job_status_str(enum myo_job_status s)
{
    return (unsigned)s < MYO_JOB_STATUS_COUNT ? status_names[s] : "unknown";
}

const char *myo_job_reason_str(enum myo_job_reason r)
{
    return (unsigned)r < MYO_REASON_COUNT ? reason_names[r] : "unknown";
}

const char *myo_event_type_str(enum myo_event_type t)
{
    return (unsigned)t <= MYO_EVENT_CANCELLED ? event_names[t] : "unknown";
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
