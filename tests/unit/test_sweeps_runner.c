/* tests/unit/test_sweeps_runner.c — the sweeps' runner (src/jobs/sweeps.c) on a job table
 * without a store or processes: this test is the pool (it takes the jobs and finishes them).
 *
 * The runner is started with a poll interval of 10^6 s, so it looks at a sweep's children
 * only when it is woken: by the hand-over of the sweep, and by the table's watch
 * (myo_jobs_set_watch) when a child starts or ends. A window of 2 for 5 variants: variants 3-5
 * are queued only if the runner reacts to the ends of the first ones, and the sweep ends only
 * if it reacts to the end of the last one. Without the watch this test hangs on its first wait
 * for a queued variant and fails when that wait gives up (WAIT_S: a bound against a hang, not a
 * measure of time: the runner reacts within microseconds, and polling would take 11 days).
 */
#include <errno.h>
#include <semaphore.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "jobs/jobs.h"
#include "jobs/sweeps.h"
#include "myoshare/sweep.h"

#define WAIT_S 120
#define VARIANTS 5

static sem_t queued; /* posted by the table's notify: a job was queued (or a cancel asked) */

static void on_notify(void *user)
{
    (void)user;
    sem_post(&queued);
}

/* Waits for a notify; false when none came within WAIT_S. */
static bool wait_queued(void)
{
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += WAIT_S;
    while (sem_timedwait(&queued, &until) != 0)
        if (errno != EINTR)
            return false;
    return true;
}

static const char sweep_doc[] =
    "{\"base\": {\"preset\": \"elbow-flexors\", \"objective\": {\"kind\": \"activation\"},"
    " \"horizon_s\": 5, \"discretization\": {\"method\": \"collocation\", \"intervals\": 20},"
    " \"initial_state\": {\"kind\": \"holding\"}},"
    " \"grid\": {\"/load/weight_n\": [50, 60, 70, 80, 90]}}";

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = strstr(hay, needle); p != NULL; p = strstr(p + 1, needle))
        n++;
    return n;
}

int main(void)
{
    sem_init(&queued, 0, 0);
    struct myo_jobs_config cfg = {.queue_size = 16, .max_finished = 64, .max_events = 100};
    struct myo_jobs *jobs = NULL;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    myo_jobs_set_notify(jobs, on_notify, NULL);
    struct myo_sweeps_config swc = {.window = 2, .max_progress_events = 10, .poll_s = 1e6};
    struct myo_sweeps *sweeps = NULL;
    CHECK(myo_sweeps_new(jobs, &swc, &sweeps) == MYO_OK);

    char *plan = NULL;
    size_t plan_len = 0;
    double limit = 0;
    struct myo_error_list *errors = calloc(1, sizeof *errors);
    CHECK(myo_sweep_plan(sweep_doc, strlen(sweep_doc), NULL, 60, &plan, &plan_len, &limit,
                         errors) == MYO_OK);
    free(errors);
    struct myo_job *sweep = NULL;
    CHECK(myo_jobs_submit(jobs, plan, plan_len, limit, "", NULL, &sweep) == MYO_SUBMIT_OK);
    free(plan);

    /* the pool: every job taken is finished at once (failed: its row says so) */
    int finished = 0, takes = 0;
    bool hung = false;
    while (finished < VARIANTS && !hung) {
        struct myo_blob *request = NULL;
        double tl = 0;
        uint64_t serial = 0;
        struct myo_job *job = myo_jobs_take(jobs, &request, &tl, &serial);
        if (job == NULL) {
            hung = !wait_queued();
            continue;
        }
        takes++;
        CHECK(job != sweep); /* the sweep itself is the runner's */
        myo_blob_unref(request);
        myo_jobs_finish(jobs, job, MYO_JOB_FAILED, MYO_REASON_SOLVER_ERROR, "not solved here", NULL,
                        0);
        myo_jobs_unref(jobs, job);
        finished++;
    }
    CHECK(!hung);
    CHECK(finished == VARIANTS);
    CHECK(takes == VARIANTS);

    /* the sweep's stream to its end: the runner was woken by the last variant's end */
    char *log = calloc(1, 1);
    size_t log_len = 0;
    uint64_t after = 0;
    for (;;) {
        struct myo_event ev;
        int r = myo_jobs_next_event(jobs, sweep, after, WAIT_S, &ev);
        CHECK(r != 0); /* a timeout: the sweep never ended */
        if (r != 1)
            break;
        char *grown = realloc(log, log_len + ev.json->len + 2);
        if (grown != NULL) {
            log = grown;
            memcpy(log + log_len, ev.json->text, ev.json->len);
            log_len += ev.json->len;
            log[log_len++] = '\n';
            log[log_len] = '\0';
        }
        after = ev.seq;
        myo_blob_unref(ev.json);
    }
    CHECK(count(log, "\"type\":\"variant_started\"") == VARIANTS);
    CHECK(count(log, "\"type\":\"variant_finished\"") == VARIANTS);
    CHECK(count(log, "\"type\":\"result\"") == 1);
    free(log);

    struct myo_job_view v;
    myo_jobs_view(jobs, sweep, &v);
    CHECK(v.status == MYO_JOB_SUCCEEDED);
    CHECK(v.result != NULL);
    if (v.result != NULL) {
        CHECK(strstr(v.result->text, "\"variants\":5") != NULL);
        CHECK(count(v.result->text, "not solved here") == VARIANTS);
    }
    myo_job_view_deinit(&v);
    myo_jobs_unref(jobs, sweep);

    myo_sweeps_free(sweeps);
    myo_jobs_stop(jobs);
    myo_jobs_free(jobs);
    sem_destroy(&queued);
    CHECK_DONE();
}
