/* src/jobs/sweeps.c — the sweeps' runner (see sweeps.h).
 *
 * DESIGN: a sweep (POST /v1/sweeps) is a job of the table whose request is its plan
 * (myoshare/sweep.h: every variant's canonical request). It is queued, stored, owned, found,
 * cancelled and streamed as any job; only myo_jobs_take() hands it here instead of to a worker
 * (myo_jobs_set_sweeps), already running and its start stored. One thread (runner_main) owns
 * every sweep it was handed. It looks at each sweep's children whenever a job of the table
 * starts or ends or has its cancel requested (myo_jobs_set_watch: the runner is woken at once,
 * so a window's next variant is queued as soon as one ends, the sweep ends when its last
 * variant does, and a sweep's cancel reaches its variants at once), and every
 * poll_s besides (for the variant_progress events, and for the children another daemon of a
 * shared store runs, whose ends this table does not see), and
 *   - submits the next variants as ordinary jobs of the sweep's owner, at most `window`
 *     unfinished at once, each with the idempotency key "\tsweep ID K" (a tab: a client's key
 *     is printable ASCII, so it can never take one). The key is what makes a sweep durable
 *     without a column of its own: after a restart (or a SIGKILL) the sweep is queued again
 *     like any running job, taken again, and submits its variants again; a variant submitted
 *     before is then the job the store holds under its key (MYO_SUBMIT_EXISTS), finished,
 *     queued or to be run again as the store says, never a second job. So every variant runs
 *     to completion once, whatever dies when. (The requests are brought to today's canonical
 *     form first, as the daemon's start brings those of keyed jobs: after an upgrade that
 *     added a default, the key still finds its job with the same request);
 *   - appends to the sweep's log a variant_started event when a child is seen running, a
 *     variant_progress event when its iterations moved (at most one per child per look, at
 *     most max_progress_events per sweep) and a variant_finished event with its summary row
 *     when it ended (myo_jobs_append_event: never thinned);
 *   - cancels every unfinished child once the sweep's cancel is requested (those never
 *     submitted get a "cancelled" row);
 *   - ends the sweep when every variant has a row: its result is the summary, rows in the
 *     order of the plan, each naming its child job.
 * After a restart the events before it are gone (as a job's iteration events are, store.h),
 * and the new run tells each variant's start and end again, from the children's stored state.
 * The runner calls the job table only (never with its own lock held); its lock guards the
 * hand-over list and quit. It does no numerics and no JSON of its own: rows, summaries and
 * plans are the codec's (myoshare/sweep.h).
 */
#include "sweeps.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "log/log.h"
#include "myoshare/codec.h"
#include "myoshare/sweep.h"

struct variant {
    char id[MYO_JOB_ID_LEN + 1]; /* its child job, "" before it was submitted */
    bool started_told;           /* variant_started appended */
    long iterations_told;        /* the iterations of its last variant_progress */
    char *row;                   /* its summary row once it ended */
};

struct sweep {
    struct myo_job *job;
    struct myo_blob *plan_text;
    struct myo_sweep_plan plan;
    struct variant *v;
    int next;  /* the next variant to submit */
    int ended; /* variants with a row */
    int open;  /* submitted, without a row */
    int progress_told;
    bool cancelling;
    struct sweep *next_sweep;
};

struct myo_sweeps {
    struct myo_jobs *jobs;
    struct myo_sweeps_config cfg;
    pthread_mutex_t lock;
    pthread_cond_t cond;
    struct sweep *handed; /* taken, not yet seen by the runner (lock) */
    bool quit, stopped;   /* lock */
    bool woken; /* a job started, ended or is to be cancelled since the last look (lock) */
    pthread_t thread;
    struct sweep *running; /* the runner's own */
};

static void log_sweep(enum myo_log_level level, const char *msg, const struct sweep *s)
{
    struct myo_log_line l;
    myo_log_begin(&l, level, msg);
    myo_log_str(&l, "job", myo_job_id(s->job));
    myo_log_int(&l, "variants", s->plan.n);
    myo_log_end(&l);
}

static void sweep_free(struct myo_sweeps *sw, struct sweep *s)
{
    if (s == NULL)
        return;
    for (int k = 0; s->v != NULL && k < s->plan.n; k++)
        free(s->v[k].row);
    free(s->v);
    myo_sweep_plan_deinit(&s->plan);
    myo_blob_unref(s->plan_text);
    myo_jobs_unref(sw->jobs, s->job);
    free(s);
}

/* The summary of the rows there are; a variant without one gets a failed row saying why. */
static char *summary(struct sweep *s, const char *missing)
{
    char **rows = calloc((size_t)s->plan.n, sizeof *rows);
    if (rows == NULL)
        return NULL;
    bool ok = true;
    for (int k = 0; k < s->plan.n && ok; k++) {
        if (s->v[k].row != NULL) {
            rows[k] = s->v[k].row;
            continue;
        }
        char *r = myo_sweep_encode_failed_row(k, s->plan.items[k].variant, "cancelled", missing, 0);
        rows[k] = r != NULL && s->v[k].id[0] != '\0' ? myo_sweep_row_with_job(r, s->v[k].id) : r;
        if (rows[k] != r)
            free(r);
        ok = rows[k] != NULL;
    }
    char *text = ok ? myo_sweep_encode_summary(s->plan.n, rows) : NULL;
    for (int k = 0; k < s->plan.n; k++)
        if (rows[k] != s->v[k].row)
            free(rows[k]);
    free(rows);
    return text;
}

/* Appends the event whose object's text is a, b and c and a closing brace. */
static void tell(struct myo_sweeps *sw, struct sweep *s, enum myo_event_type type, const char *a,
                 const char *b, const char *c, size_t c_len)
{
    size_t n = strlen(a) + strlen(b) + c_len + 1;
    char *text = malloc(n + 1);
    if (text == NULL)
        return;
    snprintf(text, n + 1, "%s%s%.*s}", a, b, (int)c_len, c);
    myo_jobs_append_event(sw->jobs, s->job, type, text, n);
    free(text);
}

/* The row of a child that ended (view), naming the child. */
static char *row_of(int k, const char *variant, const struct myo_job_view *v)
{
    char *row = NULL;
    if (v->status == MYO_JOB_SUCCEEDED && v->result != NULL) {
        struct myo_error err;
        myo_error_clear(&err);
        row = myo_sweep_encode_row(k, variant, v->result->text, v->result->len, &err);
    }
    if (row == NULL) {
        double wall = v->started_at > 0 && v->finished_at >= v->started_at
                          ? v->finished_at - v->started_at
                          : 0;
        const char *msg = v->message[0] != '\0'            ? v->message
                          : v->status == MYO_JOB_CANCELLED ? "cancelled"
                                                           : "the job has no result";
        row = myo_sweep_encode_failed_row(
            k, variant, v->status == MYO_JOB_CANCELLED ? "cancelled" : "error", msg, wall);
    }
    char *named = row != NULL ? myo_sweep_row_with_job(row, v->id) : NULL;
    free(row);
    return named;
}

/* Looks at variant k's child: tells what changed, and gives it its row when it ended. */
static void look(struct myo_sweeps *sw, struct sweep *s, int k)
{
    struct variant *var = &s->v[k];
    struct myo_job *child = myo_jobs_find(sw->jobs, var->id);
    char head[96];
    snprintf(head, sizeof head, "{\"index\":%d,\"child\":\"%s\"", k, var->id);
    if (child == NULL)
        return; /* the store cannot be read now: again at the next look */
    {
        if (s->cancelling)
            myo_jobs_cancel(sw->jobs, child);
        struct myo_job_view v;
        myo_jobs_view(sw->jobs, child, &v);
        myo_jobs_unref(sw->jobs, child);
        if (!var->started_told && v.started_at > 0) {
            const char *vt = s->plan.items[k].variant;
            tell(sw, s, MYO_EVENT_VARIANT_STARTED, head, ",\"variant\":", vt, strlen(vt));
            var->started_told = true;
        }
        if (v.status == MYO_JOB_RUNNING && v.progress != NULL &&
            v.iterations > var->iterations_told && s->progress_told < sw->cfg.max_progress_events) {
            char it[64];
            snprintf(it, sizeof it, ",\"iterations\":%d,\"progress\":", v.iterations);
            tell(sw, s, MYO_EVENT_VARIANT_PROGRESS, head, it, v.progress->text, v.progress->len);
            var->iterations_told = v.iterations;
            s->progress_told++;
        }
        if (v.status >= MYO_JOB_SUCCEEDED) {
            var->row = row_of(k, s->plan.items[k].variant, &v);
            char st[48];
            snprintf(st, sizeof st, ",\"status\":\"%s\",\"row\":", myo_job_status_str(v.status));
            if (var->row != NULL)
                tell(sw, s, MYO_EVENT_VARIANT_FINISHED, head, st, var->row, strlen(var->row));
        }
        myo_job_view_deinit(&v);
    }
    if (var->row != NULL) {
        s->ended++;
        s->open--;
    }
}

/* One look at a sweep; true when it ended (its job finished). */
static bool step(struct myo_sweeps *sw, struct sweep *s)
{
    if (!s->cancelling && myo_jobs_cancel_requested(sw->jobs, s->job)) {
        s->cancelling = true;
        log_sweep(MYO_LOG_INFO, "sweep cancelling its variants", s);
    }
    /* the looks first: a variant that ended frees its place in the window for the submits
     * below, in this same look (no later wake-up may come: the runner does not poll for it) */
    for (int k = 0; k < s->next; k++)
        if (s->v[k].row == NULL && s->v[k].id[0] != '\0')
            look(sw, s, k);
    while (!s->cancelling && s->next < s->plan.n && s->open < sw->cfg.window) {
        const struct myo_sweep_plan_item *it = &s->plan.items[s->next];
        char key[96];
        snprintf(key, sizeof key, "\tsweep %s %d", myo_job_id(s->job), s->next);
        struct myo_job *child = NULL;
        enum myo_submit r = myo_jobs_submit(sw->jobs, it->request, it->request_len,
                                            it->time_limit_s, myo_job_owner(s->job), key, &child);
        if (r != MYO_SUBMIT_OK && r != MYO_SUBMIT_EXISTS) {
            if (r == MYO_SUBMIT_CONFLICT) {
                /* the key holds another request: only a store edited by hand */
                struct variant *var = &s->v[s->next];
                var->row = myo_sweep_encode_failed_row(s->next, it->variant, "error",
                                                       "the variant's idempotency key is taken", 0);
                if (var->row == NULL)
                    break;
                s->ended++;
                s->next++;
                continue;
            }
            break; /* full, draining, the store: again at the next look */
        }
        snprintf(s->v[s->next].id, sizeof s->v[s->next].id, "%s", myo_job_id(child));
        myo_jobs_unref(sw->jobs, child);
        s->open++;
        s->next++;
        if (r == MYO_SUBMIT_EXISTS)
            look(sw, s, s->next - 1); /* after a restart: it may have ended before */
    }
    if (s->cancelling && s->open == 0) {
        /* the variants never submitted end here */
        for (int k = s->next; k < s->plan.n; k++)
            if (s->v[k].row == NULL)
                s->v[k].row = myo_sweep_encode_failed_row(k, s->plan.items[k].variant, "cancelled",
                                                          "cancelled before it was queued", 0);
        s->next = s->plan.n;
        int ended = 0;
        for (int k = 0; k < s->plan.n; k++)
            ended += s->v[k].row != NULL;
        s->ended = ended;
    }
    if (s->ended < s->plan.n)
        return false;
    char *text = summary(s, "no row");
    enum myo_job_status st = s->cancelling ? MYO_JOB_CANCELLED : MYO_JOB_SUCCEEDED;
    if (text == NULL)
        myo_jobs_finish(sw->jobs, s->job, MYO_JOB_FAILED, MYO_REASON_INTERNAL,
                        "out of memory writing the summary", NULL, 0);
    else
        myo_jobs_finish(sw->jobs, s->job, st, MYO_REASON_NONE, NULL, text, strlen(text));
    free(text);
    myo_jobs_save(sw->jobs);
    log_sweep(MYO_LOG_INFO, s->cancelling ? "sweep cancelled" : "sweep finished", s);
    return true;
}

/* A sweep the runner will not run: queued again in the store, or failed without one. */
static void set_aside(struct myo_sweeps *sw, struct sweep *s)
{
    if (myo_jobs_suspend(sw->jobs, s->job))
        return;
    char *text = s->v != NULL ? summary(s, "the daemon stopped before the variant ended") : NULL;
    myo_jobs_finish(sw->jobs, s->job, MYO_JOB_FAILED, MYO_REASON_SHUTDOWN,
                    "the daemon stopped before the sweep finished", text,
                    text != NULL ? strlen(text) : 0);
    free(text);
    myo_jobs_save(sw->jobs);
}

/* A variant's request in today's canonical form: what the daemon's start made of the stored
 * requests of keyed jobs (myo_store_rewrite_requests), so that the variant's job, rewritten
 * after an upgrade, is found again under its key with the same request. Unchanged when it
 * does not decode (it did when the sweep was accepted) or memory runs out. */
static void canonical_today(struct myo_sweep_plan_item *it, struct myo_problem *pb,
                            struct myo_error_list *errors)
{
    struct myo_limits ceiling; /* accepted under the limits of its day */
    myo_limits_ceiling(&ceiling);
    if (myo_codec_decode_request(it->request, it->request_len, &ceiling, pb, errors) != MYO_OK)
        return;
    struct myo_error err;
    char *canon = myo_codec_encode_request(pb, &err);
    if (canon == NULL)
        return;
    free(it->request);
    it->request = canon;
    it->request_len = strlen(canon);
}

/* Reads the plan of a sweep just handed over; false (the job failed) when it is unreadable. */
static bool prepare(struct myo_sweeps *sw, struct sweep *s)
{
    enum myo_status st = myo_sweep_plan_decode(s->plan_text->text, s->plan_text->len, &s->plan);
    if (st == MYO_OK) {
        s->v = calloc((size_t)s->plan.n, sizeof *s->v);
        struct myo_problem *pb = malloc(sizeof *pb);
        struct myo_error_list *errors = malloc(sizeof *errors);
        if (pb != NULL && errors != NULL)
            for (int k = 0; k < s->plan.n; k++)
                canonical_today(&s->plan.items[k], pb, errors);
        free(pb);
        free(errors);
        if (s->v != NULL) {
            log_sweep(MYO_LOG_INFO, "sweep started", s);
            return true;
        }
        st = MYO_E_NOMEM;
    }
    myo_jobs_finish(sw->jobs, s->job, MYO_JOB_FAILED, MYO_REASON_INTERNAL,
                    st == MYO_E_NOMEM ? "out of memory reading the sweep"
                                      : "the sweep's stored plan cannot be read",
                    NULL, 0);
    myo_jobs_save(sw->jobs);
    return false;
}

static void *runner_main(void *arg)
{
    struct myo_sweeps *sw = arg;
    pthread_mutex_lock(&sw->lock);
    while (!sw->quit) {
        struct sweep *got = sw->handed;
        sw->handed = NULL;
        sw->woken = false; /* what happens from now on is seen by this look or wakes the next */
        pthread_mutex_unlock(&sw->lock);
        while (got != NULL) {
            struct sweep *s = got;
            got = s->next_sweep;
            if (!prepare(sw, s)) {
                sweep_free(sw, s);
                continue;
            }
            /* in the order taken: appended at the end */
            struct sweep **tail = &sw->running;
            while (*tail != NULL)
                tail = &(*tail)->next_sweep;
            s->next_sweep = NULL;
            *tail = s;
        }
        bool draining = myo_jobs_draining(sw->jobs);
        for (struct sweep **p = &sw->running; *p != NULL;) {
            struct sweep *s = *p;
            if (!draining && step(sw, s)) {
                *p = s->next_sweep;
                sweep_free(sw, s);
            } else {
                if (draining)
                    for (int k = 0; k < s->next; k++)
                        if (s->v[k].row == NULL && s->v[k].id[0] != '\0')
                            look(sw, s, k); /* the rows of the children the drain lets end */
                p = &s->next_sweep;
            }
        }
        pthread_mutex_lock(&sw->lock);
        if (sw->quit || sw->handed != NULL || sw->woken)
            continue;
        struct timespec until;
        clock_gettime(CLOCK_MONOTONIC, &until);
        long ns = until.tv_nsec + (long)(sw->cfg.poll_s * 1e9);
        until.tv_sec += ns / 1000000000L;
        until.tv_nsec = ns % 1000000000L;
        pthread_cond_timedwait(&sw->cond, &sw->lock, &until);
    }
    pthread_mutex_unlock(&sw->lock);
    return NULL;
}

/* A job of the table started, ended or is to be cancelled (myo_jobs_set_watch: the table's lock is
 * held, and the runner's is never held while calling the table, so the order is always table then
 * runner). */
static void on_watch(void *user)
{
    struct myo_sweeps *sw = user;
    pthread_mutex_lock(&sw->lock);
    sw->woken = true;
    pthread_cond_signal(&sw->cond);
    pthread_mutex_unlock(&sw->lock);
}

static void on_taken(void *user, struct myo_job *job, struct myo_blob *plan)
{
    struct myo_sweeps *sw = user;
    struct sweep *s = calloc(1, sizeof *s);
    if (s == NULL) {
        myo_jobs_finish(sw->jobs, job, MYO_JOB_FAILED, MYO_REASON_INTERNAL,
                        "out of memory starting the sweep", NULL, 0);
        myo_jobs_save(sw->jobs);
        myo_blob_unref(plan);
        myo_jobs_unref(sw->jobs, job);
        return;
    }
    s->job = job;
    s->plan_text = plan;
    pthread_mutex_lock(&sw->lock);
    bool stopped = sw->stopped;
    if (!stopped) {
        s->next_sweep = sw->handed;
        sw->handed = s;
        pthread_cond_signal(&sw->cond);
    }
    pthread_mutex_unlock(&sw->lock);
    if (stopped) {
        set_aside(sw, s);
        sweep_free(sw, s);
    }
}

enum myo_status myo_sweeps_new(struct myo_jobs *jobs, const struct myo_sweeps_config *cfg,
                               struct myo_sweeps **out)
{
    struct myo_sweeps *sw = calloc(1, sizeof *sw);
    if (sw == NULL)
        return MYO_E_NOMEM;
    sw->jobs = jobs;
    if (cfg != NULL)
        sw->cfg = *cfg;
    if (sw->cfg.window <= 0)
        sw->cfg.window = 4;
    if (sw->cfg.max_progress_events <= 0)
        sw->cfg.max_progress_events = 1000;
    if (!(sw->cfg.poll_s > 0))
        sw->cfg.poll_s = 0.2;
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_mutex_init(&sw->lock, NULL);
    pthread_cond_init(&sw->cond, &ca);
    pthread_condattr_destroy(&ca);
    if (pthread_create(&sw->thread, NULL, runner_main, sw) != 0) {
        pthread_cond_destroy(&sw->cond);
        pthread_mutex_destroy(&sw->lock);
        free(sw);
        return MYO_E_NOMEM;
    }
    myo_jobs_set_watch(jobs, on_watch, sw);
    myo_jobs_set_sweeps(jobs, on_taken, sw);
    *out = sw;
    return MYO_OK;
}

void myo_sweeps_stop(struct myo_sweeps *sw)
{
    pthread_mutex_lock(&sw->lock);
    if (sw->stopped) {
        pthread_mutex_unlock(&sw->lock);
        return;
    }
    sw->quit = true;
    sw->stopped = true;
    pthread_cond_signal(&sw->cond);
    pthread_mutex_unlock(&sw->lock);
    pthread_join(sw->thread, NULL);
    /* what the runner holds, and what was handed to it last */
    struct sweep *lists[2] = {sw->running, sw->handed};
    sw->running = sw->handed = NULL;
    for (int i = 0; i < 2; i++) {
        while (lists[i] != NULL) {
            struct sweep *s = lists[i];
            lists[i] = s->next_sweep;
            set_aside(sw, s);
            sweep_free(sw, s);
        }
    }
}

void myo_sweeps_free(struct myo_sweeps *sw)
{
    if (sw == NULL)
        return;
    myo_sweeps_stop(sw);
    myo_jobs_set_watch(sw->jobs, NULL, NULL); /* under the table's lock: no call is under way */
    pthread_cond_destroy(&sw->cond);
    pthread_mutex_destroy(&sw->lock);
    free(sw);
}
