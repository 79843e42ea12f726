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
 * Likewise a sweep's cancel reaches its variants' jobs because the cancel request wakes the
 * runner.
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

struct rig {
    struct myo_jobs *jobs;
    struct myo_sweeps *sweeps;
    struct myo_job *sweep;
};

/* A table, a runner that never polls (window 2) and the sweep of sweep_doc submitted. */
static void rig_up(struct rig *g)
{
    struct myo_jobs_config cfg = {.queue_size = 16, .max_finished = 64, .max_events = 100};
    CHECK(myo_jobs_new(&cfg, &g->jobs) == MYO_OK);
    myo_jobs_set_notify(g->jobs, on_notify, NULL);
    struct myo_sweeps_config swc = {.window = 2, .max_progress_events = 10, .poll_s = 1e6};
    CHECK(myo_sweeps_new(g->jobs, &swc, &g->sweeps) == MYO_OK);
    char *plan = NULL;
    size_t plan_len = 0;
    double limit = 0;
    struct myo_error_list *errors = calloc(1, sizeof *errors);
    CHECK(myo_sweep_plan(sweep_doc, strlen(sweep_doc), NULL, 60, &plan, &plan_len, &limit,
                         errors) == MYO_OK);
    free(errors);
    CHECK(myo_jobs_submit(g->jobs, plan, plan_len, limit, "", NULL, &g->sweep) == MYO_SUBMIT_OK);
    free(plan);
}

static void rig_down(struct rig *g)
{
    myo_jobs_unref(g->jobs, g->sweep);
    myo_sweeps_free(g->sweeps);
    myo_jobs_stop(g->jobs);
    myo_jobs_free(g->jobs);
    while (sem_trywait(&queued) == 0)
        ;
}

/* The next job queued, taken (running), waiting for a notify when none is; NULL when none
 * came within WAIT_S. */
static struct myo_job *take(struct myo_jobs *jobs)
{
    for (;;) {
        struct myo_blob *request = NULL;
        double tl = 0;
        uint64_t serial = 0;
        struct myo_job *job = myo_jobs_take(jobs, &request, &tl, &serial);
        myo_blob_unref(request);
        if (job != NULL)
            return job;
        if (!wait_queued())
            return NULL;
    }
}

/* The sweep's events to its end, one a line; NULL when it did not end within WAIT_S. */
static char *stream(struct myo_jobs *jobs, struct myo_job *sweep)
{
    char *log = calloc(1, 1);
    size_t log_len = 0;
    uint64_t after = 0;
    for (;;) {
        struct myo_event ev;
        int r = myo_jobs_next_event(jobs, sweep, after, WAIT_S, &ev);
        if (r == 0) {
            free(log);
            return NULL;
        }
        if (r != 1)
            return log;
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
}

/* Every variant run to its end: the runner refills its window and ends the sweep when woken
 * by the variants' ends. */
static void test_runs_to_end(void)
{
    struct rig g;
    rig_up(&g);
    int finished = 0;
    while (finished < VARIANTS) {
        struct myo_job *job = take(g.jobs);
        CHECK(job != NULL); /* NULL: the runner did not queue the next variant */
        if (job == NULL)
            break;
        CHECK(job != g.sweep); /* the sweep itself is the runner's */
        myo_jobs_finish(g.jobs, job, MYO_JOB_FAILED, MYO_REASON_SOLVER_ERROR, "not solved here",
                        NULL, 0);
        myo_jobs_unref(g.jobs, job);
        finished++;
    }
    CHECK(finished == VARIANTS);
    char *log = stream(g.jobs, g.sweep);
    CHECK(log != NULL); /* NULL: the sweep never ended */
    if (log != NULL) {
        CHECK(count(log, "\"type\":\"variant_started\"") == VARIANTS);
        CHECK(count(log, "\"type\":\"variant_finished\"") == VARIANTS);
        CHECK(count(log, "\"type\":\"result\"") == 1);
    }
    free(log);
    struct myo_job_view v;
    myo_jobs_view(g.jobs, g.sweep, &v);
    CHECK(v.status == MYO_JOB_SUCCEEDED);
    CHECK(v.result != NULL);
    if (v.result != NULL) {
        CHECK(strstr(v.result->text, "\"variants\":5") != NULL);
        CHECK(count(v.result->text, "not solved here") == VARIANTS);
    }
    myo_job_view_deinit(&v);
    rig_down(&g);
}

/* The sweep cancelled while its first variant runs and its second is queued: woken by the
 * cancel request, the runner cancels both (the queued one ends at once, the running one is
 * asked to stop), queues no other, and ends the sweep cancelled once the running one ended. */
static void test_cancel(void)
{
    struct rig g;
    rig_up(&g);
    struct myo_job *first = take(g.jobs);
    CHECK(first != NULL);
    if (first == NULL) {
        rig_down(&g);
        return;
    }
    CHECK(myo_jobs_cancel(g.jobs, g.sweep) == MYO_CANCEL_REQUESTED);
    /* each cancel request notifies (the pool forwards it to the worker) */
    while (!myo_jobs_cancel_requested(g.jobs, first))
        if (!wait_queued())
            break;
    CHECK(myo_jobs_cancel_requested(g.jobs, first));
    myo_jobs_finish(g.jobs, first, MYO_JOB_CANCELLED, MYO_REASON_NONE, "cancelled", NULL, 0);
    myo_jobs_unref(g.jobs, first);
    char *log = stream(g.jobs, g.sweep);
    CHECK(log != NULL);
    if (log != NULL) {
        CHECK(count(log, "\"type\":\"variant_finished\"") == 2);
        CHECK(count(log, "\"type\":\"cancelled\"") == 1);
    }
    free(log);
    struct myo_blob *request = NULL;
    double tl = 0;
    uint64_t serial = 0;
    CHECK(myo_jobs_take(g.jobs, &request, &tl, &serial) == NULL); /* nothing queued since */
    struct myo_job_view v;
    myo_jobs_view(g.jobs, g.sweep, &v);
    CHECK(v.status == MYO_JOB_CANCELLED);
    CHECK(v.result != NULL);
    if (v.result != NULL)
        CHECK(count(v.result->text, "cancelled before it was queued") == VARIANTS - 2);
    myo_job_view_deinit(&v);
    rig_down(&g);
}

int main(void)
{
    sem_init(&queued, 0, 0);
    test_runs_to_end();
    test_cancel();
    sem_destroy(&queued);
    CHECK_DONE();
}
