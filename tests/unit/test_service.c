/* tests/unit/test_service.c — the daemon's modules without HTTP or processes: the pipe frame
 * parser, the job table (queue, cancel, events, thinning, forgetting, waiting), the documents,
 * the planning page's files (page.h).
 */
#include <pthread.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "http/auth.h"
#include "http/page.h"
#include "http/render.h"
#include "jobs/jobs.h"
#include "jobs/worker.h"
#include "log/log.h"

static void test_frames(void)
{
    unsigned char buf[64];
    myo_frame_header(buf, MYO_FRAME_PROGRESS, 3);
    memcpy(buf + 5, "abc", 3);
    struct myo_frame f;
    for (size_t n = 0; n < 8; n++)
        CHECK(myo_frame_parse(buf, n, &f) == 0); /* incomplete */
    CHECK(myo_frame_parse(buf, 8, &f) == 8);
    CHECK(f.type == MYO_FRAME_PROGRESS && f.len == 3 && memcmp(f.payload, "abc", 3) == 0);
    /* an empty payload */
    myo_frame_header(buf, MYO_FRAME_HELLO, 0);
    CHECK(myo_frame_parse(buf, 5, &f) == 5 && f.type == MYO_FRAME_HELLO && f.len == 0);
    /* length 0, unknown type, oversized */
    memset(buf, 0, 5);
    CHECK(myo_frame_parse(buf, 5, &f) == -1);
    myo_frame_header(buf, 'Z', 1);
    CHECK(myo_frame_parse(buf, 6, &f) == -1);
    buf[0] = 0x7f;
    buf[4] = MYO_FRAME_RESULT;
    CHECK(myo_frame_parse(buf, 5, &f) == -1);
    unsigned char u[8];
    myo_put_u64(u, 0x0102030405060708ull);
    CHECK(u[0] == 1 && u[7] == 8 && myo_get_u64(u) == 0x0102030405060708ull);
}

static int notified;
static void on_notify(void *user)
{
    (void)user;
    notified++;
}

static int count_events(struct myo_jobs *jobs, struct myo_job *job, int *iterations, uint64_t *last)
{
    int n = 0;
    uint64_t after = 0;
    *iterations = 0;
    struct myo_event ev;
    while (myo_jobs_next_event(jobs, job, after, 0, &ev) == 1) {
        CHECK(ev.seq > after);
        after = ev.seq;
        if (ev.type == MYO_EVENT_ITERATION)
            (*iterations)++;
        myo_blob_unref(ev.json);
        n++;
    }
    *last = after;
    return n;
}

static void test_jobs_lifecycle(void)
{
    struct myo_jobs_config cfg = {.queue_size = 2, .max_finished = 3, .max_events = 16};
    struct myo_jobs *jobs;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    myo_jobs_set_notify(jobs, on_notify, NULL);

    struct myo_job *a, *b, *c;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 60, "", NULL, &a) == MYO_SUBMIT_OK);
    CHECK(myo_jobs_submit(jobs, "{}", 2, 30, "", NULL, &b) == MYO_SUBMIT_OK);
    CHECK(myo_jobs_submit(jobs, "{}", 2, 60, "", NULL, &c) == MYO_SUBMIT_FULL);
    CHECK(notified == 2);
    CHECK(myo_job_id_valid(myo_job_id(a)) && strcmp(myo_job_id(a), myo_job_id(b)) != 0);
    CHECK(!myo_job_id_valid("abc") && !myo_job_id_valid("0123456789ABCDEF0123456789abcdef"));
    struct myo_job *found = myo_jobs_find(jobs, myo_job_id(a));
    CHECK(found == a);
    myo_jobs_unref(jobs, found);
    CHECK(myo_jobs_find(jobs, "00000000000000000000000000000000") == NULL);

    /* the queue is FIFO; take marks running and hands out the request */
    struct myo_blob *req = NULL;
    double limit = 0;
    uint64_t serial = 0;
    struct myo_job *t = myo_jobs_take(jobs, &req, &limit, &serial);
    CHECK(t == a && limit == 60 && req != NULL && strcmp(req->text, "{}") == 0 && serial > 0);
    myo_blob_unref(req);
    myo_jobs_unref(jobs, t); /* take hands out a reference of its own */

    /* cancel: b is queued (cancelled at once), a is running (requested) */
    CHECK(myo_jobs_cancel(jobs, b) == MYO_CANCEL_DONE);
    CHECK(myo_jobs_cancel(jobs, b) == MYO_CANCEL_ALREADY);
    CHECK(myo_jobs_cancel(jobs, a) == MYO_CANCEL_REQUESTED);
    CHECK(myo_jobs_cancel(jobs, a) == MYO_CANCEL_ALREADY);
    CHECK(myo_jobs_cancel_requested(jobs, a));
    CHECK(myo_jobs_take(jobs, &req, &limit, &serial) == NULL); /* b left the queue */

    /* progress, then the result; a malformed progress record is ignored */
    myo_jobs_progress(jobs, a, "{}", 2);
    myo_jobs_progress(jobs, a, "not json", 8);
    const char *p = "{\"iteration\":0}";
    myo_jobs_progress(jobs, a, p, strlen(p));
    myo_jobs_finish(jobs, a, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{\"r\":1}", 7);
    myo_jobs_progress(jobs, a, p, strlen(p)); /* after the end: ignored */
    CHECK(myo_jobs_cancel(jobs, a) == MYO_CANCEL_FINISHED);

    struct myo_job_view v;
    myo_jobs_view(jobs, a, &v);
    CHECK(v.status == MYO_JOB_SUCCEEDED && v.iterations == 1 && v.result != NULL);
    CHECK(v.started_at >= v.created_at && v.finished_at >= v.started_at);
    size_t len = 0;
    char *doc = myo_render_job(&v, &len);
    CHECK(doc != NULL && strlen(doc) == len);
    CHECK(doc != NULL && strstr(doc, "\"status\":\"succeeded\"") != NULL);
    CHECK(doc != NULL && strstr(doc, "\"result\":{\"r\":1}}") != NULL);
    CHECK(doc != NULL && strstr(doc, "\"progress\":{\"iteration\":0}") != NULL);
    free(doc);
    myo_job_view_deinit(&v);

    int iters;
    uint64_t last;
    CHECK(count_events(jobs, a, &iters, &last) == 4); /* queued started iteration result */
    CHECK(iters == 1 && last == 4);
    struct myo_event ev;
    CHECK(myo_jobs_next_event(jobs, a, last, 1.0, &ev) == -1); /* finished: no wait */
    CHECK(myo_jobs_next_event(jobs, a, 3, 0, &ev) == 1 && ev.final && ev.type == MYO_EVENT_RESULT);
    CHECK(strstr(ev.json->text, "\"result\":{\"r\":1}}") != NULL);
    myo_blob_unref(ev.json);

    /* the failed event quotes its message */
    myo_jobs_view(jobs, b, &v);
    CHECK(v.status == MYO_JOB_CANCELLED && v.started_at == 0);
    myo_job_view_deinit(&v);

    struct myo_jobs_stats st;
    myo_jobs_stats(jobs, &st);
    CHECK(st.by_status[MYO_JOB_SUCCEEDED] == 1 && st.by_status[MYO_JOB_CANCELLED] == 1);
    CHECK(st.rejected_full_total == 1 && st.submitted_total == 2 && st.solve_count == 1);
    CHECK(st.solve_buckets[MYO_SOLVE_BUCKETS] == 1);

    /* forgetting: more than max_finished (3) finished jobs drop the oldest (b, then a) */
    for (int i = 0; i < 2; i++) {
        struct myo_job *x;
        CHECK(myo_jobs_submit(jobs, "{}", 2, 1, "", NULL, &x) == MYO_SUBMIT_OK);
        struct myo_job *y = myo_jobs_take(jobs, &req, &limit, &serial);
        CHECK(y == x);
        myo_blob_unref(req);
        myo_jobs_finish(jobs, y, MYO_JOB_FAILED, MYO_REASON_TIME_LIMIT, "said \"no\"\n", NULL, 0);
        if (i == 0) {
            CHECK(myo_jobs_next_event(jobs, y, 2, 0, &ev) == 1 && ev.type == MYO_EVENT_FAILED);
            CHECK(strstr(ev.json->text,
                         "\"reason\":\"time_limit\",\"message\":\"said \\\"no\\\"\\n\"") != NULL);
            myo_blob_unref(ev.json);
        }
        myo_jobs_unref(jobs, y);
        myo_jobs_unref(jobs, x);
    }
    char id[MYO_JOB_ID_LEN + 1];
    memcpy(id, myo_job_id(b), sizeof id);
    CHECK(myo_jobs_find(jobs, id) == NULL); /* forgotten, though we still hold a reference */
    CHECK(strcmp(myo_job_id(b), id) == 0);
    found = myo_jobs_find(jobs, myo_job_id(a));
    CHECK(found == a);
    myo_jobs_unref(jobs, found);
    myo_jobs_stats(jobs, &st);
    CHECK(st.evicted_total == 1 && st.failed_by_reason[MYO_REASON_TIME_LIMIT] == 2);

    /* drain: queued jobs fail, new ones are refused */
    struct myo_job *q;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, "", NULL, &q) == MYO_SUBMIT_OK);
    myo_jobs_drain(jobs);
    myo_jobs_view(jobs, q, &v);
    CHECK(v.status == MYO_JOB_FAILED && v.reason == MYO_REASON_SHUTDOWN);
    myo_job_view_deinit(&v);
    struct myo_job *r;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, "", NULL, &r) == MYO_SUBMIT_DRAINING);
    myo_jobs_unref(jobs, q);
    myo_jobs_unref(jobs, a);
    myo_jobs_unref(jobs, b);
    myo_jobs_free(jobs);
}

static void test_thinning(void)
{
    struct myo_jobs_config cfg = {.queue_size = 4, .max_finished = 10, .max_events = 16};
    struct myo_jobs *jobs;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    struct myo_job *job;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, "", NULL, &job) == MYO_SUBMIT_OK);
    struct myo_blob *req;
    double limit;
    uint64_t serial;
    CHECK(myo_jobs_take(jobs, &req, &limit, &serial) == job);
    myo_blob_unref(req);
    myo_jobs_unref(jobs, job);
    for (int i = 0; i < 1000; i++) {
        char p[64];
        int n = snprintf(p, sizeof p, "{\"iteration\":%d}", i);
        myo_jobs_progress(jobs, job, p, (size_t)n);
    }
    myo_jobs_finish(jobs, job, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{}", 2);
    int iters;
    uint64_t last;
    int n = count_events(jobs, job, &iters, &last);
    CHECK(iters <= 16 && iters >= 8);
    CHECK(n == iters + 3);
    /* the kept iterations span the run: the first is 0, the last is in the second half */
    struct myo_event ev;
    CHECK(myo_jobs_next_event(jobs, job, 2, 0, &ev) == 1 && ev.type == MYO_EVENT_ITERATION);
    CHECK(strstr(ev.json->text, "\"iteration\":0}") != NULL);
    myo_blob_unref(ev.json);
    struct myo_job_view v;
    myo_jobs_view(jobs, job, &v);
    CHECK(v.iterations == 1000 && v.last_seq == last);
    CHECK(strcmp(v.progress->text, "{\"iteration\":999}") == 0);
    myo_job_view_deinit(&v);
    myo_jobs_unref(jobs, job);
    myo_jobs_free(jobs);
}

struct waiter {
    struct myo_jobs *jobs;
    struct myo_job *job;
    int rc;
    uint64_t seq;
};

static void *wait_event(void *arg)
{
    struct waiter *w = arg;
    struct myo_event ev;
    w->rc = myo_jobs_next_event(w->jobs, w->job, 1, 10.0, &ev);
    if (w->rc == 1) {
        w->seq = ev.seq;
        myo_blob_unref(ev.json);
    }
    return NULL;
}

static void test_waiting(void)
{
    struct myo_jobs_config cfg = {.queue_size = 4, .max_finished = 10, .max_events = 16};
    struct myo_jobs *jobs;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    struct myo_job *job;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, "", NULL, &job) == MYO_SUBMIT_OK);
    struct myo_event ev;
    double t0 = myo_log_mono_s();
    CHECK(myo_jobs_next_event(jobs, job, 1, 0.05, &ev) == 0); /* times out */
    CHECK(myo_log_mono_s() - t0 >= 0.04);
    /* a waiter is woken by the next event */
    struct waiter w = {jobs, job, 99, 0};
    pthread_t th;
    pthread_create(&th, NULL, wait_event, &w);
    usleep(20000);
    struct myo_blob *req;
    double limit;
    uint64_t serial;
    CHECK(myo_jobs_take(jobs, &req, &limit, &serial) == job);
    myo_blob_unref(req);
    myo_jobs_unref(jobs, job);
    pthread_join(th, NULL);
    CHECK(w.rc == 1 && w.seq == 2);
    /* and by stop */
    struct waiter w2 = {jobs, job, 99, 0};
    w2.rc = 99;
    pthread_create(&th, NULL, wait_event, &w2);
    usleep(20000);
    myo_jobs_stop(jobs);
    pthread_join(th, NULL);
    CHECK(w2.rc == 1); /* seq 2 exists after 1 */
    CHECK(myo_jobs_next_event(jobs, job, 2, 5.0, &ev) == -2);
    myo_jobs_finish(jobs, job, MYO_JOB_CANCELLED, MYO_REASON_NONE, NULL, NULL, 0);
    myo_jobs_unref(jobs, job);
    myo_jobs_free(jobs);
}

static void test_render(void)
{
    char head[96];
    CHECK(myo_render_event_head(head, sizeof head, false, 7, MYO_EVENT_RESULT) == 0);
    size_t n = myo_render_event_head(head, sizeof head, true, 7, MYO_EVENT_ITERATION);
    CHECK(n == strlen(head) && strcmp(head, "id: 7\nevent: iteration\ndata: ") == 0);
    CHECK(strcmp(myo_render_event_tail(true), "\n\n") == 0);
    CHECK(strcmp(myo_render_heartbeat(false), "{\"type\":\"heartbeat\"}\n") == 0);
    CHECK(myo_render_heartbeat(true)[0] == ':');

    size_t len;
    char *s = myo_render_submitted("0123456789abcdef0123456789abcdef", &len);
    CHECK(s != NULL &&
          strcmp(s, "{\"id\":\"0123456789abcdef0123456789abcdef\",\"status\":\"queued\"}") == 0);
    free(s);

    struct myo_jobs_stats js;
    memset(&js, 0, sizeof js);
    js.by_status[MYO_JOB_RUNNING] = 2;
    js.solve_count = 3;
    js.solve_buckets[MYO_SOLVE_BUCKETS] = 3;
    struct myo_pool_stats ps;
    memset(&ps, 0, sizeof ps);
    ps.configured = 2;
    ps.busy = 1;
    static struct myo_http_stats hs;
    hs.requests_by_code[200] = 5;
    struct myo_metrics m = {&js, &ps, &hs, true, false, 1.5, "9.9"};
    s = myo_render_metrics(&m, &len);
    CHECK(s != NULL && strlen(s) == len);
    CHECK(s != NULL && strstr(s, "myoshare_jobs{status=\"running\"} 2\n") != NULL);
    CHECK(s != NULL && strstr(s, "myoshare_workers_busy 1\n") != NULL);
    CHECK(s != NULL && strstr(s, "myoshare_http_requests_total{code=\"200\"} 5\n") != NULL);
    CHECK(s != NULL &&
          strstr(s, "myoshare_solve_duration_seconds_bucket{le=\"+Inf\"} 3\n") != NULL);
    CHECK(s != NULL && strstr(s, "# TYPE myoshare_solve_duration_seconds histogram\n") != NULL);
    CHECK(s != NULL && strstr(s, "myoshare_build_info{version=\"9.9\"} 1\n") != NULL);
    free(s);

    struct myo_buf b = {0};
    myo_buf_quoted(&b, "a\"b\x01\xff", 16);
    char *q = myo_buf_take(&b, &len);
    CHECK(q != NULL && strcmp(q, "\"a\\\"b\\u0001\\ufffd\"") == 0);
    free(q);
    char ts[32];
    myo_log_format_time(0.5, ts, sizeof ts);
    CHECK(strcmp(ts, "1970-01-01T00:00:00.500Z") == 0);
}

/* access control (issue #4): the token file, the constant-time check, reload, the buckets */
static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        fclose(f);
    }
}

static void test_auth(void)
{
    uint8_t d[MYO_SHA256_LEN];
    char hex[MYO_OWNER_LEN + 1];
    myo_sha256("abc", 3, d); /* FIPS 180-2 test vector */
    myo_sha256_hex(d, hex);
    CHECK(strcmp(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad") == 0);

    char dir[] = "/tmp/myo-auth-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[64];
    snprintf(path, sizeof path, "%s/tokens", dir);
    /* "abc" hashed, a plaintext token, comments and blanks (with CRLF and surrounding blanks) */
    write_file(path, "# clients\n\n  sha256:BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF"
                     "61F20015AD \r\nplain-token\n   # indented comment\n");
    struct myo_auth *a = NULL;
    struct myo_error err;
    CHECK(myo_auth_new(path, &a, &err) == MYO_OK && myo_auth_count(a) == 2);
    char owner[MYO_OWNER_LEN + 1] = "";
    CHECK(a != NULL && myo_auth_check(a, "abc", 3, owner) && strcmp(owner, hex) == 0);
    CHECK(a != NULL && myo_auth_check(a, "plain-token", 11, owner));
    CHECK(a != NULL && !myo_auth_check(a, "plain-toke", 10, owner));
    CHECK(a != NULL && !myo_auth_check(a, "plain-token2", 12, owner));
    CHECK(a != NULL && !myo_auth_check(a, "", 0, owner));
    /* a reload replaces the set; a bad file keeps the old one and says which line */
    write_file(path, "new-token\n");
    int count = 0;
    CHECK(a != NULL && myo_auth_reload(a, &count, &err) == MYO_OK && count == 1);
    CHECK(a != NULL && myo_auth_check(a, "new-token", 9, owner));
    CHECK(a != NULL && !myo_auth_check(a, "plain-token", 11, owner));
    write_file(path, "ok\nsha256:12\n");
    CHECK(a != NULL && myo_auth_reload(a, &count, &err) == MYO_E_INVALID);
    CHECK(strstr(err.message, "line 2") != NULL && strstr(err.message, "sha256:12") == NULL);
    CHECK(a != NULL && myo_auth_check(a, "new-token", 9, owner) && myo_auth_count(a) == 1);
    write_file(path, "two words\n");
    CHECK(a != NULL && myo_auth_reload(a, &count, &err) == MYO_E_INVALID);
    CHECK(strstr(err.message, "two") == NULL); /* never the content */
    write_file(path, "# only a comment\n");
    CHECK(a != NULL && myo_auth_reload(a, &count, &err) == MYO_E_INVALID);
    unlink(path);
    CHECK(a != NULL && myo_auth_reload(a, &count, &err) == MYO_E_INVALID);
    CHECK(a != NULL && myo_auth_check(a, "new-token", 9, owner));
    myo_auth_free(a);
    struct myo_auth *b = NULL;
    CHECK(myo_auth_new(path, &b, &err) == MYO_E_INVALID && b == NULL);
    rmdir(dir);

    /* a bucket of 3, refilled at 2 a second; streams at most 2 per client */
    struct myo_clients_config cc = {2.0, 3.0, 2};
    struct myo_clients *c = NULL;
    CHECK(myo_clients_new(&cc, &c) == MYO_OK);
    int retry = 0;
    for (int i = 0; i < 3; i++)
        CHECK(myo_clients_take(c, "k", 100.0, &retry));
    CHECK(!myo_clients_take(c, "k", 100.0, &retry) && retry == 1);
    CHECK(myo_clients_take(c, "other", 100.0, &retry)); /* each client its own bucket */
    CHECK(myo_clients_take(c, "k", 100.5, &retry));     /* one refilled after 0.5 s */
    CHECK(!myo_clients_take(c, "k", 100.5, &retry));
    CHECK(myo_clients_take(c, "k", 110.0, &retry) && myo_clients_take(c, "k", 110.0, &retry) &&
          myo_clients_take(c, "k", 110.0, &retry) && !myo_clients_take(c, "k", 110.0, &retry));
    CHECK(myo_clients_stream_open(c, "k") && myo_clients_stream_open(c, "k"));
    CHECK(!myo_clients_stream_open(c, "k"));
    CHECK(myo_clients_stream_open(c, "other"));
    myo_clients_stream_close(c, "k");
    CHECK(myo_clients_stream_open(c, "k"));
    myo_clients_free(c);
    struct myo_clients_config off = {0, 1, 0};
    CHECK(myo_clients_new(&off, &c) == MYO_OK);
    for (int i = 0; i < 100; i++)
        CHECK(myo_clients_take(c, "k", 1.0, &retry) && myo_clients_stream_open(c, "k"));
    myo_clients_free(c);

    /* a job's owner */
    struct myo_jobs_config jc = {.queue_size = 4, .max_finished = 4, .max_events = 100};
    struct myo_jobs *jobs = NULL;
    CHECK(myo_jobs_new(&jc, &jobs) == MYO_OK);
    struct myo_job *j1 = NULL, *j2 = NULL;
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, hex, NULL, &j1) == MYO_SUBMIT_OK);
    CHECK(myo_jobs_submit(jobs, "{}", 2, 1, NULL, NULL, &j2) == MYO_SUBMIT_OK);
    CHECK(j1 != NULL && strcmp(myo_job_owner(j1), hex) == 0);
    CHECK(j2 != NULL && strcmp(myo_job_owner(j2), "") == 0);
    myo_jobs_unref(jobs, j1);
    myo_jobs_unref(jobs, j2);
    myo_jobs_drain(jobs);
    myo_jobs_free(jobs);
}

/* The planning page's files (issue #20): the compiled-in ones, the library read from a
 * directory by its two fixed names, nothing else. */
static void test_page(void)
{
    char dir[] = "/tmp/myoshare-page-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    struct myo_page *p = NULL;
    const char *missing = "unset";
    struct myo_error err;
    CHECK(myo_page_new(dir, &p, &missing, &err) == MYO_OK && p != NULL);
    if (p == NULL)
        return;
    CHECK(missing != NULL && strcmp(missing, "dygraph.min.js") == 0);
    CHECK(strcmp(myo_page_asset_dir(p), dir) == 0);
    const struct myo_page_file *f = myo_page_find(p, "/");
    CHECK(f != NULL && f->html && strstr(f->type, "text/html") == f->type);
    CHECK(f != NULL && f->len > 100 && memcmp(f->data, "<!DOCTYPE html>", 15) == 0);
    CHECK(myo_page_find(p, "/index.html") == f);
    const struct myo_page_file *js = myo_page_find(p, "/app.js");
    CHECK(js != NULL && !js->html && strncmp(js->type, "text/javascript", 15) == 0);
    CHECK(myo_page_find(p, "/lib/dygraph.min.js") == NULL); /* not in the directory */
    CHECK(myo_page_find(p, "/app.js/") == NULL && myo_page_find(p, "/lib/") == NULL);
    size_t embedded = 0;
    for (size_t i = 0; i < myo_page_embedded_count; i++)
        embedded += myo_page_embedded[i].len;
    CHECK(myo_page_bytes(p) == embedded);
    myo_page_free(p);

    /* the two library files, by their names: served at /lib/, their bytes counted */
    char path[256];
    const char *names[] = {"dygraph.min.js", "dygraph.min.css", "dygraph.js"};
    for (int i = 0; i < 3; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        FILE *out = fopen(path, "w");
        CHECK(out != NULL);
        if (out != NULL) {
            fprintf(out, "/* %s */", names[i]);
            fclose(out);
        }
    }
    CHECK(myo_page_new(dir, &p, &missing, &err) == MYO_OK && p != NULL);
    if (p != NULL) {
        CHECK(missing == NULL);
        f = myo_page_find(p, "/lib/dygraph.min.js");
        CHECK(f != NULL && f->len == strlen("/* dygraph.min.js */") &&
              memcmp(f->data, "/* dygraph.min.js */", f->len) == 0);
        CHECK(myo_page_find(p, "/lib/dygraph.min.css") != NULL);
        CHECK(myo_page_find(p, "/lib/dygraph.js") == NULL); /* only the two named */
        CHECK(myo_page_bytes(p) ==
              embedded + strlen("/* dygraph.min.js */") + strlen("/* dygraph.min.css */"));
        myo_page_free(p);
    }
    for (int i = 0; i < 3; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        unlink(path);
    }
    rmdir(dir);
    myo_page_free(NULL);
}

int main(void)
{
    test_frames();
    test_jobs_lifecycle();
    test_thinning();
    test_waiting();
    test_render();
    test_auth();
    test_page();
    CHECK_DONE();
}
