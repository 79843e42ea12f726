/* tests/unit/test_store.c — the job store (store.h) and the job table on top of it, without
 * HTTP or processes: insert and idempotency, the life of a job, reading back, pending jobs,
 * retention, the schema version, and a table recovering from a store.
 *
 * test_store            the suite on SQLite, in a temporary data directory
 * test_store URL        the same suite on the PostgreSQL database of URL (an empty one:
 *                       tests/pg/pg_cluster.sh starts a throwaway server for it), and what is
 *                       PostgreSQL's own: a password never in the location or an error, a
 *                       server stopped and started again under an open store (with
 *                       MYO_TEST_PG_CTL, the command that stops and starts it), and the
 *                       shared queue of several daemons: concurrent claims, leases, expiry,
 *                       a refused late final write, NOTIFY, and two job tables on one
 *                       database (in place of the one-daemon recovery test).
 */
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "jobs/jobs.h"
#include "log/log.h"
#include "store/store.h"

static char dir[] = "/tmp/myo-test-store-XXXXXX";
static const char *url; /* NULL: SQLite in dir */

static struct myo_store_record queued(const char *id, const char *request, const char *key,
                                      double created)
{
    static struct myo_store_event ev;
    ev = (struct myo_store_event){1, MYO_EVENT_QUEUED, "{\"seq\":1}", 9};
    struct myo_store_record r = {.owner = "",
                                 .idem_key = key,
                                 .request = request,
                                 .request_len = strlen(request),
                                 .status = MYO_JOB_QUEUED,
                                 .created_at = created,
                                 .time_limit_s = 60,
                                 .seq_reserved = MYO_STORE_SEQ_BLOCK,
                                 .events = &ev,
                                 .n_events = 1};
    snprintf(r.id, sizeof r.id, "%s", id);
    return r;
}

static const char *id_of(int i)
{
    static char ids[8][MYO_JOB_ID_LEN + 1];
    snprintf(ids[i], sizeof ids[i], "%032x", i + 1);
    return ids[i];
}

static int pending_seen;
static char pending_first[MYO_JOB_ID_LEN + 1];
static void on_pending(void *user, const struct myo_store_record *r)
{
    (void)user;
    if (pending_seen++ == 0)
        snprintf(pending_first, sizeof pending_first, "%s", r->id);
}

static int pruned;
static void on_pruned(void *user, const char *id)
{
    (void)user;
    (void)id;
    pruned++;
}

/* GET /v1/jobs's listing: what the store hands out, in order */
static struct myo_store_summary listed[8];
static int n_listed;
static void on_listed(void *user, const struct myo_store_summary *sum)
{
    (void)user;
    if (n_listed < 8)
        listed[n_listed] = *sum;
    n_listed++;
}

static int list(struct myo_store *s, const char *owner, long max)
{
    struct myo_error err;
    n_listed = 0;
    memset(listed, 0, sizeof listed);
    return myo_store_list_owned(s, owner, max, on_listed, NULL, &err) == MYO_OK ? n_listed : -1;
}

/* A "later version" of the canonical form: {"a":9} gains a field with its default. */
static int rewrite_calls;
static char *later_canonical(void *user, const char *request, size_t len)
{
    rewrite_calls++;
    if (user != NULL)
        return NULL; /* leave every request as it is */
    if (len == 7 && memcmp(request, "{\"a\":9}", 7) == 0)
        return strdup("{\"a\":9,\"b\":0}");
    char *same = malloc(len + 1);
    if (same != NULL) {
        memcpy(same, request, len);
        same[len] = '\0';
    }
    return same;
}

/* Writes the schema version the way a newer daemon would have: with the store's own shell
 * (sqlite3, psql); false when that shell is not installed. */
static bool set_schema_version(int version)
{
    char cmd[512];
    if (url == NULL)
        snprintf(cmd, sizeof cmd, "sqlite3 %s/myoshare.db 'PRAGMA user_version=%d' 2>/dev/null",
                 dir, version);
    else /* the URL through the environment: no quoting of it in a shell command */
        snprintf(cmd, sizeof cmd,
                 "psql -X -q -v ON_ERROR_STOP=1 -d \"$MYO_TEST_STORE_URL\" -c \"UPDATE meta SET "
                 "value = '%d' WHERE key = 'schema_version'\" >/dev/null",
                 version);
    return system(cmd) == 0;
}

static void test_store(void)
{
    struct myo_store_config cfg = {dir, url};
    struct myo_store *s = NULL;
    struct myo_error err;
    CHECK(myo_store_open(&cfg, &s, &err) == MYO_OK);
    if (s == NULL)
        return;
    /* SQLite: one daemon per directory; PostgreSQL: several daemons share the database */
    struct myo_store *s2 = NULL;
    if (url == NULL) {
        CHECK(myo_store_open(&cfg, &s2, &err) != MYO_OK && s2 == NULL);
        CHECK(strstr(err.message, "another myoshared") != NULL);
        CHECK(!myo_store_shared(s));
        struct myo_store_record *none = NULL;
        CHECK(myo_store_claim(s, "d", 10, NULL, 0, &none, &err) == MYO_E_UNSUPPORTED &&
              none == NULL);
    } else {
        CHECK(myo_store_open(&cfg, &s2, &err) == MYO_OK && s2 != NULL);
        CHECK(myo_store_shared(s) && myo_store_shared(s2));
        myo_store_close(s2);
    }

    char existing[MYO_JOB_ID_LEN + 1];
    struct myo_store_record r = queued(id_of(0), "{\"a\":1}", "k1", 100);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    r = queued(id_of(1), "{\"a\":1}", "k1", 101);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_SAME);
    CHECK(strcmp(existing, id_of(0)) == 0);
    r = queued(id_of(1), "{\"a\":2}", "k1", 101);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_CONFLICT);
    r.owner = "someone-else"; /* keys are per owner */
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    r = queued(id_of(2), "{\"a\":3}", NULL, 102);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    r = queued(id_of(2), "{\"a\":3}", NULL, 102); /* the same id twice: refused */
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_FAILED);

    /* the key lookup of an idempotent retry (a full queue): the holder of the owner's key,
     * compared with the request, and nothing written */
    memset(existing, 0, sizeof existing);
    r = queued(id_of(3), "{\"a\":1}", "k1", 103);
    CHECK(myo_store_find_key(s, &r, existing, &err) == MYO_STORE_SAME);
    CHECK(strcmp(existing, id_of(0)) == 0);
    r = queued(id_of(3), "{\"a\":9}", "k1", 103);
    CHECK(myo_store_find_key(s, &r, existing, &err) == MYO_STORE_CONFLICT);
    r = queued(id_of(3), "{\"a\":1}", "k-none", 103);
    CHECK(myo_store_find_key(s, &r, existing, &err) == MYO_STORE_ABSENT);
    r.owner = "nobody-has-k1";
    r.idem_key = "k1";
    CHECK(myo_store_find_key(s, &r, existing, &err) == MYO_STORE_ABSENT);
    struct myo_store_record *own = NULL;
    CHECK(myo_store_get(s, id_of(3), &own, &err) == MYO_OK && own == NULL);
    /* a job read for its owner only: another owner's is not there */
    CHECK(myo_store_get_owned(s, id_of(0), "", &own, &err) == MYO_OK && own != NULL);
    myo_store_record_free(own);
    own = NULL;
    CHECK(myo_store_get_owned(s, id_of(0), "someone-else", &own, &err) == MYO_OK && own == NULL);

    /* job 0 runs and succeeds */
    struct myo_store_event started = {2, MYO_EVENT_STARTED, "{\"seq\":2}", 9};
    CHECK(myo_store_started(s, id_of(0), 110, 1, 2000, &started, &err) == MYO_OK);
    struct myo_store_event log[] = {{1, MYO_EVENT_QUEUED, "{\"seq\":1}", 9},
                                    {2, MYO_EVENT_STARTED, "{\"seq\":2}", 9},
                                    {3, MYO_EVENT_ITERATION, "{\"seq\":3}", 9},
                                    {4, MYO_EVENT_RESULT, "{\"seq\":4,\"r\":1}", 15}};
    struct myo_store_record fin = {.status = MYO_JOB_SUCCEEDED,
                                   .message = "",
                                   .started_at = 110,
                                   .finished_at = 120,
                                   .iterations = 1,
                                   .progress = "{\"i\":0}",
                                   .progress_len = 7,
                                   /* texts by their length, not up to a NUL: the daemon's
                                    * result is a slice of its final event (jobs.c) */
                                   .result = "{\"r\":1}} and what follows",
                                   .result_len = 7,
                                   .events = log,
                                   .n_events = 4};
    snprintf(fin.id, sizeof fin.id, "%s", id_of(0));
    CHECK(myo_store_finish(s, &fin, &err) == MYO_OK);
    struct myo_store_record *got = NULL;
    CHECK(myo_store_get(s, id_of(0), &got, &err) == MYO_OK && got != NULL);
    if (got != NULL) {
        CHECK(got->status == MYO_JOB_SUCCEEDED && got->attempts == 1);
        CHECK(got->n_events == 4 && got->events[3].type == MYO_EVENT_RESULT);
        CHECK(strcmp(got->events[3].json, "{\"seq\":4,\"r\":1}") == 0);
        CHECK(got->result != NULL && strcmp(got->result, "{\"r\":1}") == 0);
        CHECK(got->result_len == 7);
        CHECK(got->seq_reserved == 2000 && got->finished_at == 120);
        CHECK(strcmp(got->idem_key, "k1") == 0 && strcmp(got->request, "{\"a\":1}") == 0);
        myo_store_record_free(got);
    }
    CHECK(myo_store_get(s, "ffffffffffffffffffffffffffffffff", &got, &err) == MYO_OK &&
          got == NULL);

    /* an owner's listing (GET /v1/jobs): its jobs only, newest first, at most max */
    CHECK(list(s, "", 10) == 2);
    CHECK(strcmp(listed[0].id, id_of(2)) == 0 && listed[0].status == MYO_JOB_QUEUED);
    CHECK(listed[0].created_at == 102 && listed[0].started_at == 0 && listed[0].finished_at == 0);
    CHECK(strcmp(listed[1].id, id_of(0)) == 0 && listed[1].status == MYO_JOB_SUCCEEDED);
    CHECK(listed[1].created_at == 100 && listed[1].started_at == 110 &&
          listed[1].finished_at == 120);
    CHECK(list(s, "", 1) == 1 && strcmp(listed[0].id, id_of(2)) == 0);
    CHECK(list(s, "someone-else", 10) == 1 && strcmp(listed[0].id, id_of(1)) == 0);
    CHECK(list(s, "nobody", 10) == 0);

    /* job 2 starts, then its worker dies: queued again with its attempts */
    CHECK(myo_store_started(s, id_of(2), 111, 1, 0, NULL, &err) == MYO_OK);
    CHECK(myo_store_requeue(s, id_of(2), 1, &err) == MYO_OK);
    pending_seen = 0;
    CHECK(myo_store_load_pending(s, on_pending, NULL, &err) == MYO_OK);
    CHECK(pending_seen == 2 && strcmp(pending_first, id_of(1)) == 0); /* submission order */

    /* retention: only finished jobs, by count then by age */
    pruned = 0;
    long n = -1;
    CHECK(myo_store_prune(s, 1000, 86400, 1, on_pruned, NULL, &n, &err) == MYO_OK);
    CHECK(n == 0 && pruned == 0); /* one finished job, one allowed */
    CHECK(myo_store_prune(s, 1000, 100, 10, on_pruned, NULL, &n, &err) == MYO_OK);
    CHECK(n == 1 && pruned == 1); /* finished at 120 < 1000 - 100 */
    CHECK(myo_store_get(s, id_of(0), &got, &err) == MYO_OK && got == NULL);
    /* its key went with it */
    r = queued(id_of(3), "{\"a\":9}", "k1", 130);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);

    /* after an upgrade the stored requests of the keyed jobs (ids 1 and 3, not 2) are brought
     * to today's canonical form, so that a retry of job 3 is the same request again */
    r = queued(id_of(4), "{\"a\":9,\"b\":0}", "k1", 131);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_CONFLICT);
    rewrite_calls = 0;
    CHECK(myo_store_rewrite_requests(s, later_canonical, NULL, &n, &err) == MYO_OK);
    CHECK(rewrite_calls == 2 && n == 1);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_SAME);
    CHECK(strcmp(existing, id_of(3)) == 0);
    CHECK(myo_store_get(s, id_of(3), &got, &err) == MYO_OK && got != NULL);
    if (got != NULL) {
        CHECK(strcmp(got->request, "{\"a\":9,\"b\":0}") == 0);
        myo_store_record_free(got);
    }
    /* already canonical, or left as it is: nothing written */
    CHECK(myo_store_rewrite_requests(s, later_canonical, NULL, &n, &err) == MYO_OK && n == 0);
    static int leave_as_is;
    CHECK(myo_store_rewrite_requests(s, later_canonical, &leave_as_is, &n, &err) == MYO_OK &&
          n == 0);

    /* more events than one statement carries (PostgreSQL writes a job and its events in one
     * statement when they fit: store_pg.c), at the insert and at the end: all of them kept */
    enum { MANY = 600 };
    static struct myo_store_event many[MANY];
    static char texts[MANY][24];
    for (int i = 0; i < MANY; i++) {
        int len = snprintf(texts[i], sizeof texts[i], "{\"seq\":%d}", i + 1);
        many[i] = (struct myo_store_event){(uint64_t)i + 1,
                                           i == 0          ? MYO_EVENT_QUEUED
                                           : i == MANY - 1 ? MYO_EVENT_RESULT
                                                           : MYO_EVENT_ITERATION,
                                           texts[i], (size_t)len};
    }
    r = queued(id_of(7), "{\"a\":7}", NULL, 140);
    r.events = many;
    r.n_events = 300;
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    struct myo_store_record end = {.status = MYO_JOB_SUCCEEDED,
                                   .message = "",
                                   .started_at = 141,
                                   .finished_at = 142,
                                   .events = many,
                                   .n_events = MANY};
    snprintf(end.id, sizeof end.id, "%s", id_of(7));
    CHECK(myo_store_finish(s, &end, &err) == MYO_OK);
    CHECK(myo_store_get(s, id_of(7), &got, &err) == MYO_OK && got != NULL);
    if (got != NULL) {
        CHECK(got->status == MYO_JOB_SUCCEEDED && got->started_at == 141);
        CHECK(got->n_events == MANY);
        int in_order = 0;
        for (int i = 0; i < got->n_events && i < MANY; i++)
            in_order +=
                got->events[i].seq == (uint64_t)i + 1 && strcmp(got->events[i].json, texts[i]) == 0;
        CHECK(in_order == MANY);
        CHECK(got->events[MANY - 1].type == MYO_EVENT_RESULT);
        myo_store_record_free(got);
    }
    myo_store_close(s);

    /* an unknown schema version is refused, with both versions in words */
    if (set_schema_version(7)) {
        CHECK(myo_store_open(&cfg, &s, &err) != MYO_OK && s == NULL);
        CHECK(strstr(err.message, "schema version 7") != NULL);
        CHECK(set_schema_version(url == NULL ? MYO_STORE_SCHEMA_VERSION
                                             : MYO_STORE_PG_SCHEMA_VERSION));
    }
    /* a store that is neither a directory's nor PostgreSQL's is refused, not taken for SQLite */
    struct myo_store_config bad = {dir, "mysql://localhost/jobs"};
    CHECK(myo_store_open(&bad, &s, &err) == MYO_E_INVALID && s == NULL);
}

/* The table on the store: submit commits, idempotency, recovery after a "crash". */
static void test_table_recovery(void)
{
    struct myo_store_config scfg = {dir, url};
    struct myo_store *s = NULL;
    struct myo_error err;
    CHECK(myo_store_open(&scfg, &s, &err) == MYO_OK);
    if (s == NULL)
        return;
    struct myo_jobs_config cfg = {
        .queue_size = 8, .max_finished = 1, .max_events = 16, .store = s, .max_attempts = 2};
    struct myo_jobs *jobs = NULL;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    long q = -1, rq = -1, f = -1;
    CHECK(myo_jobs_recover(jobs, &q, &rq, &f, &err) == MYO_OK);
    CHECK(q == 3 && rq == 0 && f == 0); /* ids 1, 2 and 3 of test_store, still queued */
    struct myo_job *a = NULL, *b = NULL;
    CHECK(myo_jobs_submit(jobs, "{\"x\":1}", 7, 5, "", "key", &a) == MYO_SUBMIT_OK);
    CHECK(myo_jobs_submit(jobs, "{\"x\":1}", 7, 5, "", "key", &b) == MYO_SUBMIT_EXISTS);
    CHECK(a != NULL && a == b);
    myo_jobs_unref(jobs, b);
    CHECK(myo_jobs_submit(jobs, "{\"x\":2}", 7, 5, "", "key", &b) == MYO_SUBMIT_CONFLICT);
    CHECK(strcmp(myo_job_owner(a), "") == 0);
    char aid[MYO_JOB_ID_LEN + 1];
    snprintf(aid, sizeof aid, "%s", myo_job_id(a));
    myo_jobs_unref(jobs, a);

    /* take the three in order; the first one's worker dies twice: attempts exhausted */
    struct myo_blob *req = NULL;
    double limit;
    uint64_t serial;
    struct myo_job *t = myo_jobs_take(jobs, &req, &limit, &serial);
    CHECK(t != NULL && strcmp(myo_job_id(t), id_of(1)) == 0);
    myo_blob_unref(req);
    CHECK(myo_jobs_retry(jobs, t, "killed by signal 9"));
    struct myo_job *t2 = myo_jobs_take(jobs, &req, &limit, &serial);
    CHECK(t2 == t); /* first in line again */
    myo_blob_unref(req);
    CHECK(!myo_jobs_retry(jobs, t2, "killed by signal 9"));
    struct myo_job_view v;
    myo_jobs_view(jobs, t, &v);
    CHECK(v.status == MYO_JOB_FAILED && v.reason == MYO_REASON_ATTEMPTS_EXHAUSTED &&
          v.attempts == 2);
    myo_job_view_deinit(&v);
    myo_jobs_unref(jobs, t);
    myo_jobs_unref(jobs, t2);
    /* the next one is left running: a "crash" of the daemon follows */
    t = myo_jobs_take(jobs, &req, &limit, &serial);
    CHECK(t != NULL && strcmp(myo_job_id(t), id_of(2)) == 0);
    myo_blob_unref(req);
    myo_jobs_progress(jobs, t, "{\"iteration\":0}", 15);
    myo_jobs_unref(jobs, t);
    myo_jobs_free(jobs); /* no drain: as if the process had died */
    myo_store_close(s);

    CHECK(myo_store_open(&scfg, &s, &err) == MYO_OK);
    if (s == NULL)
        return;
    cfg.store = s;
    CHECK(myo_jobs_new(&cfg, &jobs) == MYO_OK);
    CHECK(myo_jobs_recover(jobs, &q, &rq, &f, &err) == MYO_OK);
    /* id 2 had been started twice (test_store's and this one): the limit, so it fails */
    CHECK(q == 2 && rq == 0 && f == 1);
    struct myo_job *j2 = myo_jobs_find(jobs, id_of(2));
    CHECK(j2 != NULL);
    if (j2 != NULL) {
        myo_jobs_view(jobs, j2, &v);
        CHECK(v.status == MYO_JOB_FAILED && v.reason == MYO_REASON_ATTEMPTS_EXHAUSTED);
        myo_job_view_deinit(&v);
        myo_jobs_unref(jobs, j2);
    }
    /* the finished first one is read back from the store (max_finished 1 evicted it) */
    struct myo_job *j1 = myo_jobs_find(jobs, id_of(1));
    CHECK(j1 != NULL);
    if (j1 != NULL) {
        struct myo_event ev;
        uint64_t after = 0;
        int finals = 0, rc;
        while ((rc = myo_jobs_next_event(jobs, j1, after, 0, &ev)) == 1) {
            finals += ev.final;
            after = ev.seq;
            myo_blob_unref(ev.json);
        }
        CHECK(rc == -1 && finals == 1);
        myo_jobs_unref(jobs, j1);
    }
    /* the idempotency key survived */
    CHECK(myo_jobs_submit(jobs, "{\"x\":1}", 7, 5, "", "key", &b) == MYO_SUBMIT_EXISTS);
    CHECK(b != NULL && strcmp(myo_job_id(b), aid) == 0);
    myo_jobs_unref(jobs, b);
    myo_jobs_free(jobs);
    myo_store_close(s);
}

/* PostgreSQL's own: the password of a connection string is never shown. */
static void test_pg_password(void)
{
    const char *host = getenv("PGHOST");
    if (host == NULL)
        return;
    char with_password[512];
    snprintf(with_password, sizeof with_password, "postgresql://postgres:s3cret-word@/%s?host=%s",
             getenv("PGDATABASE") != NULL ? getenv("PGDATABASE") : "postgres", host);
    struct myo_store_config cfg = {dir, with_password};
    struct myo_store *s = NULL;
    struct myo_error err;
    /* the throwaway server trusts its socket: the password is not needed, only carried */
    CHECK(myo_store_open(&cfg, &s, &err) == MYO_OK && s != NULL);
    if (s != NULL) {
        CHECK(strstr(myo_store_location(s), "s3cret") == NULL);
        CHECK(strncmp(myo_store_location(s), "postgresql://postgres@", 22) == 0);
        myo_store_close(s);
    }
    /* libpq's keyword=value form too */
    snprintf(with_password, sizeof with_password,
             "host=%s user=postgres password=s3cret-word dbname=%s", host,
             getenv("PGDATABASE") != NULL ? getenv("PGDATABASE") : "postgres");
    CHECK(myo_store_open(&cfg, &s, &err) == MYO_OK && s != NULL);
    if (s != NULL) {
        CHECK(strstr(myo_store_location(s), "s3cret") == NULL);
        myo_store_close(s);
    }
    snprintf(with_password, sizeof with_password,
             "postgresql://postgres:s3cret-word@/no_such_database?host=%s", host);
    CHECK(myo_store_open(&cfg, &s, &err) != MYO_OK && s == NULL);
    CHECK(strstr(err.message, "no_such_database") != NULL);
    CHECK(strstr(err.message, "s3cret") == NULL);
}

/* PostgreSQL's own: the server stopped and started again under an open store. The calls
 * while it is down fail with words; the first one after it is back reconnects and works. */
static void test_pg_restart(void)
{
    const char *ctl = getenv("MYO_TEST_PG_CTL");
    if (ctl == NULL)
        return;
    struct myo_store_config cfg = {dir, url};
    struct myo_store *s = NULL;
    struct myo_error err;
    CHECK(myo_store_open(&cfg, &s, &err) == MYO_OK);
    if (s == NULL)
        return;
    char existing[MYO_JOB_ID_LEN + 1];
    struct myo_store_record r = queued(id_of(5), "{\"a\":5}", "k5", 200);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s stop", ctl);
    CHECK(system(cmd) == 0);
    struct myo_store_record *got = NULL;
    myo_error_clear(&err);
    CHECK(myo_store_get(s, id_of(5), &got, &err) != MYO_OK && got == NULL);
    CHECK(strstr(err.message, "cannot reconnect") != NULL);
    r = queued(id_of(6), "{\"a\":6}", "k6", 201);
    myo_error_clear(&err);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_FAILED);
    CHECK(strstr(err.message, "cannot reconnect") != NULL);
    snprintf(cmd, sizeof cmd, "%s start", ctl);
    CHECK(system(cmd) == 0);
    CHECK(myo_store_insert(s, &r, existing, &err) == MYO_STORE_INSERTED);
    /* a restart between two calls: the next one finds its session gone and reconnects */
    snprintf(cmd, sizeof cmd, "%s stop && %s start", ctl, ctl);
    CHECK(system(cmd) == 0);
    CHECK(myo_store_get(s, id_of(5), &got, &err) == MYO_OK && got != NULL);
    if (got != NULL) {
        CHECK(got->status == MYO_JOB_QUEUED && strcmp(got->idem_key, "k5") == 0);
        myo_store_record_free(got);
    }
    /* the LISTEN connection came back too: a wait reconnects and says to look */
    CHECK(myo_store_wait(s, 0.01, &err) >= 0);
    CHECK(myo_store_wait(s, 0.01, &err) >= 0);
    myo_store_close(s);
}

/* ---- PostgreSQL's own: several daemons on one database (issue 21) ---- */

struct claimer {
    struct myo_store *s;
    const char *me;
    char got[64][MYO_JOB_ID_LEN + 1];
    int n, errors;
};

static void *claim_all(void *arg)
{
    struct claimer *c = arg;
    struct myo_error err;
    for (;;) {
        struct myo_store_record *r = NULL;
        if (myo_store_claim(c->s, c->me, 30, NULL, 0, &r, &err) != MYO_OK) {
            c->errors++;
            break;
        }
        if (r == NULL)
            break;
        if (c->n < 64)
            snprintf(c->got[c->n++], MYO_JOB_ID_LEN + 1, "%s", r->id);
        myo_store_record_free(r);
    }
    return NULL;
}

static int taken_over;
static char taken_id[MYO_JOB_ID_LEN + 1];
static void on_taken(void *user, const struct myo_store_record *r)
{
    (void)user;
    taken_over++;
    snprintf(taken_id, sizeof taken_id, "%s", r->id);
}

static int renewed, renewed_cancel;
static void on_renew(void *user, const char *id, bool cancel)
{
    if (strcmp(id, (const char *)user) == 0) {
        renewed++;
        renewed_cancel += cancel;
    }
}

static const char *cid(int i)
{
    static char ids[64][MYO_JOB_ID_LEN + 1];
    snprintf(ids[i], sizeof ids[i], "c%031x", i + 1);
    return ids[i];
}

/* The store's claims and leases: two claimers at once get every job exactly once; a lease
 * that runs out puts the job back, and the first run's end is refused; a job that may not
 * run again is handed over to be ended; renewals carry the cancel flag; NOTIFY wakes. */
static void test_pg_claims(void)
{
    struct myo_store_config cfg = {dir, url};
    struct myo_store *s1 = NULL, *s2 = NULL;
    struct myo_error err;
    CHECK(myo_store_open(&cfg, &s1, &err) == MYO_OK && myo_store_open(&cfg, &s2, &err) == MYO_OK);
    if (s1 == NULL || s2 == NULL) {
        myo_store_close(s1);
        myo_store_close(s2);
        return;
    }
    /* whatever earlier tests left queued is claimed away first */
    struct claimer sweep = {.s = s1, .me = "sweeper"};
    claim_all(&sweep);
    CHECK(sweep.errors == 0);
    CHECK(myo_store_wait(s2, 0.01, &err) == 1); /* LISTEN set up: look once */
    char existing[MYO_JOB_ID_LEN + 1];
    const int n = 40;
    for (int i = 0; i < n; i++) {
        struct myo_store_record r = queued(cid(i), "{\"c\":1}", NULL, 300 + i);
        CHECK(myo_store_insert(s1, &r, existing, &err) == MYO_STORE_INSERTED);
    }
    CHECK(myo_store_wait(s2, 5, &err) == 1); /* the inserts' NOTIFY reached the other one */
    long nq = 0;
    CHECK(myo_store_count_queued(s2, &nq, &err) == MYO_OK && nq == n);

    struct claimer a = {.s = s1, .me = "daemon-a"}, b = {.s = s2, .me = "daemon-b"};
    pthread_t ta, tb;
    CHECK(pthread_create(&ta, NULL, claim_all, &a) == 0);
    CHECK(pthread_create(&tb, NULL, claim_all, &b) == 0);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    CHECK(a.errors == 0 && b.errors == 0 && a.n + b.n == n);
    int seen[64] = {0};
    for (int k = 0; k < 2; k++) {
        struct claimer *c = k == 0 ? &a : &b;
        for (int i = 0; i < c->n; i++)
            for (int j = 0; j < n; j++)
                seen[j] += strcmp(c->got[i], cid(j)) == 0;
    }
    int once = 0;
    for (int j = 0; j < n; j++)
        once += seen[j] == 1;
    CHECK(once == n); /* every job claimed, none twice */
    CHECK(myo_store_count_queued(s1, &nq, &err) == MYO_OK && nq == 0);

    /* renewals: the owner's jobs only, with the cancel flag set on another connection */
    const char *rid = b.n > 0 ? b.got[0] : a.got[0];
    const char *owner = b.n > 0 ? "daemon-b" : "daemon-a";
    CHECK(myo_store_cancel(s1, rid, &err) == MYO_OK);
    renewed = renewed_cancel = 0;
    CHECK(myo_store_renew(s2, owner, 30, on_renew, (void *)rid, &err) == MYO_OK);
    CHECK(renewed == 1 && renewed_cancel == 1);
    renewed = 0;
    CHECK(myo_store_renew(s2, "daemon-c", 30, on_renew, (void *)rid, &err) == MYO_OK);
    CHECK(renewed == 0);

    /* a lease that ran out: queued again (the attempt counted), the old run's end refused */
    struct myo_store_record r = queued(cid(50), "{\"c\":2}", NULL, 400);
    CHECK(myo_store_insert(s1, &r, existing, &err) == MYO_STORE_INSERTED);
    struct myo_store_record *got = NULL;
    /* the claim is the start: started_at stored; the record says it had none before, and
     * comes with its events */
    CHECK(myo_store_claim(s1, "daemon-a", 0.001, NULL, 400.5, &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && strcmp(got->id, cid(50)) == 0 && got->attempts == 1);
    CHECK(got != NULL && got->started_at == 0 && got->status == MYO_JOB_RUNNING);
    CHECK(got != NULL && got->n_events == 1 && got->events[0].seq == 1 &&
          got->events[0].type == MYO_EVENT_QUEUED);
    myo_store_record_free(got);
    CHECK(myo_store_get(s2, cid(50), &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && got->started_at == 400.5 && got->status == MYO_JOB_RUNNING);
    myo_store_record_free(got);
    usleep(20000);
    long requeued = 0;
    taken_over = 0;
    CHECK(myo_store_expire(s2, "daemon-b", 30, 3, on_taken, NULL, &requeued, &err) == MYO_OK);
    CHECK(requeued == 1 && taken_over == 0);
    /* a job that ran before says so (started_at), for its new start to be written in full */
    CHECK(myo_store_claim(s2, "daemon-b", 30, NULL, 401, &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && strcmp(got->id, cid(50)) == 0 && got->attempts == 2);
    CHECK(got != NULL && got->started_at == 400.5);
    myo_store_record_free(got);
    static struct myo_store_event fin[2];
    fin[0] = (struct myo_store_event){1026, MYO_EVENT_STARTED, "{\"seq\":1026}", 12};
    fin[1] = (struct myo_store_event){1027, MYO_EVENT_RESULT, "{\"seq\":1027}", 12};
    struct myo_store_record done = queued(cid(50), "{\"c\":2}", NULL, 400);
    done.status = MYO_JOB_SUCCEEDED;
    done.finished_at = 401;
    done.events = fin;
    done.n_events = 2;
    bool lost = false;
    CHECK(myo_store_finish_leased(s1, &done, "daemon-a", &lost, &err) == MYO_OK && lost);
    CHECK(myo_store_get(s1, cid(50), &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && got->status == MYO_JOB_RUNNING && got->n_events == 1);
    myo_store_record_free(got);
    CHECK(myo_store_finish_leased(s2, &done, "daemon-b", &lost, &err) == MYO_OK && !lost);
    CHECK(myo_store_finish_leased(s2, &done, "daemon-b", &lost, &err) == MYO_OK && lost);
    CHECK(myo_store_get(s1, cid(50), &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && got->status == MYO_JOB_SUCCEEDED && got->n_events == 3);
    myo_store_record_free(got);

    /* past max_attempts a lease that ran out is not queued again: handed to be ended */
    r = queued(cid(51), "{\"c\":3}", NULL, 402);
    CHECK(myo_store_insert(s1, &r, existing, &err) == MYO_STORE_INSERTED);
    CHECK(myo_store_claim(s1, "daemon-a", 0.001, NULL, 0, &got, &err) == MYO_OK && got != NULL);
    myo_store_record_free(got);
    usleep(20000);
    CHECK(myo_store_expire(s2, "daemon-b", 30, 1, on_taken, NULL, &requeued, &err) == MYO_OK);
    CHECK(requeued == 0 && taken_over == 1 && strcmp(taken_id, cid(51)) == 0);
    /* ... and leased to the one that ends it: a claim of it by id finds nothing queued */
    CHECK(myo_store_claim(s1, "daemon-a", 30, cid(51), 0, &got, &err) == MYO_OK && got == NULL);
    done = queued(cid(51), "{\"c\":3}", NULL, 402);
    done.status = MYO_JOB_FAILED;
    done.reason = MYO_REASON_ATTEMPTS_EXHAUSTED;
    done.finished_at = 403;
    done.n_events = 0;
    CHECK(myo_store_finish_leased(s2, &done, "daemon-b", &lost, &err) == MYO_OK && !lost);
    /* a claim by id (to cancel a queued job) does not count an attempt */
    r = queued(cid(52), "{\"c\":4}", NULL, 404);
    CHECK(myo_store_insert(s1, &r, existing, &err) == MYO_STORE_INSERTED);
    CHECK(myo_store_claim(s2, "daemon-b", 30, cid(52), 0, &got, &err) == MYO_OK && got != NULL);
    CHECK(got != NULL && got->attempts == 0 && got->status == MYO_JOB_RUNNING);
    myo_store_record_free(got);
    myo_store_close(s1);
    myo_store_close(s2);
}

/* Two job tables on one database, as two daemons: a submit on one is found, deduplicated and
 * cancelled on the other; a table that dies under a running job loses it to the other when
 * its lease runs out, and the job ends once. */
static void test_table_shared(void)
{
    struct myo_store_config scfg = {dir, url};
    struct myo_store *sa = NULL, *sb = NULL;
    struct myo_error err;
    CHECK(myo_store_open(&scfg, &sa, &err) == MYO_OK && myo_store_open(&scfg, &sb, &err) == MYO_OK);
    if (sa == NULL || sb == NULL) {
        myo_store_close(sa);
        myo_store_close(sb);
        return;
    }
    struct myo_jobs_config cfg = {.queue_size = 8,
                                  .max_finished = 4,
                                  .max_events = 16,
                                  .store = sa,
                                  .max_attempts = 3,
                                  .lease_s = 1};
    struct myo_jobs *a = NULL, *b = NULL;
    CHECK(myo_jobs_new(&cfg, &a) == MYO_OK);
    cfg.store = sb;
    CHECK(myo_jobs_new(&cfg, &b) == MYO_OK);
    if (a == NULL || b == NULL)
        return;
    CHECK(myo_jobs_daemon_id(a) != NULL && strcmp(myo_jobs_daemon_id(a), myo_jobs_daemon_id(b)));
    long q, rq, f;
    CHECK(myo_jobs_recover(a, &q, &rq, &f, &err) == MYO_OK);
    struct myo_blob *req = NULL;
    double limit;
    uint64_t serial;
    /* the queue empty first (what the store tests left): taken and ended on a */
    struct myo_job *t;
    while ((t = myo_jobs_take(a, &req, &limit, &serial)) != NULL) {
        myo_blob_unref(req);
        myo_jobs_finish(a, t, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{}", 2);
        myo_jobs_save(a);
        myo_jobs_unref(a, t);
    }

    struct myo_job *ja = NULL, *jb = NULL;
    CHECK(myo_jobs_submit(a, "{\"s\":1}", 7, 5, "", "shared-key", &ja) == MYO_SUBMIT_OK);
    CHECK(myo_jobs_submit(b, "{\"s\":1}", 7, 5, "", "shared-key", &jb) == MYO_SUBMIT_EXISTS);
    CHECK(ja != NULL && jb != NULL && strcmp(myo_job_id(ja), myo_job_id(jb)) == 0);
    CHECK(myo_jobs_submit(b, "{\"s\":2}", 7, 5, "", "shared-key", &t) == MYO_SUBMIT_CONFLICT);
    char id1[MYO_JOB_ID_LEN + 1];
    snprintf(id1, sizeof id1, "%s", myo_job_id(ja));
    myo_jobs_unref(b, jb);
    struct myo_job_view v;
    jb = myo_jobs_find(b, id1);
    CHECK(jb != NULL);
    if (jb != NULL) {
        myo_jobs_view(b, jb, &v);
        CHECK(v.status == MYO_JOB_QUEUED && v.attempts == 0);
        myo_job_view_deinit(&v);
        myo_jobs_unref(b, jb);
    }
    /* b claims it (a submitted it); a sees it running there, and cancels it through the store */
    t = myo_jobs_take(b, &req, &limit, &serial);
    CHECK(t != NULL && strcmp(myo_job_id(t), id1) == 0);
    myo_blob_unref(req);
    CHECK(myo_jobs_take(a, &req, &limit, &serial) == NULL); /* claimed exactly once */
    myo_jobs_view(a, ja, &v);
    CHECK(v.status == MYO_JOB_QUEUED); /* a's snapshot of the submit ... */
    myo_job_view_deinit(&v);
    myo_jobs_unref(a, ja);
    ja = myo_jobs_find(a, id1); /* ... and the store's state now */
    CHECK(ja != NULL);
    if (ja != NULL && t != NULL) {
        myo_jobs_view(a, ja, &v);
        CHECK(v.status == MYO_JOB_RUNNING && v.attempts == 1);
        myo_job_view_deinit(&v);
        CHECK(myo_jobs_cancel(a, ja) == MYO_CANCEL_REQUESTED);
        /* b's next lease renewal (every MYO_JOBS_RENEW_S) passes it on */
        for (int i = 0; i < 200 && !myo_jobs_cancel_requested(b, t); i++)
            usleep(50000);
        CHECK(myo_jobs_cancel_requested(b, t));
        myo_jobs_finish(b, t, MYO_JOB_CANCELLED, MYO_REASON_NONE, "cancelled", NULL, 0);
        myo_jobs_save(b);
        myo_jobs_unref(a, ja);
        ja = myo_jobs_find(a, id1);
        CHECK(ja != NULL);
        if (ja != NULL) {
            myo_jobs_view(a, ja, &v);
            CHECK(v.status == MYO_JOB_CANCELLED);
            myo_job_view_deinit(&v);
        }
    }
    myo_jobs_unref(a, ja);
    myo_jobs_unref(b, t);

    /* a cancel on b of a job queued by a: ended at once, by b */
    CHECK(myo_jobs_submit(a, "{\"s\":3}", 7, 5, "", NULL, &ja) == MYO_SUBMIT_OK);
    jb = ja != NULL ? myo_jobs_find(b, myo_job_id(ja)) : NULL;
    CHECK(jb != NULL && myo_jobs_cancel(b, jb) == MYO_CANCEL_DONE);
    if (jb != NULL) {
        myo_jobs_view(a, ja, &v); /* a's snapshot: a re-reads what the store says at events */
        myo_job_view_deinit(&v);
        uint64_t after = 0;
        struct myo_event ev;
        int finals = 0, rc;
        while ((rc = myo_jobs_next_event(a, ja, after, 5, &ev)) == 1) {
            finals += ev.final;
            after = ev.seq;
            myo_blob_unref(ev.json);
        }
        CHECK(rc == -1 && finals == 1 && after == 2); /* queued, cancelled */
        myo_jobs_unref(b, jb);
    }
    myo_jobs_unref(a, ja);

    /* c's lease runs out while its run goes on (a paused process, a partition longer than the
     * lease): b runs the job again; c's end comes after that, and the store refuses it. c must
     * not show that end either: the job has one final event, b's, on every daemon */
    struct myo_store *sc = NULL;
    struct myo_store_record *got5 = NULL;
    struct myo_jobs *c = NULL;
    CHECK(myo_store_open(&scfg, &sc, &err) == MYO_OK);
    struct myo_jobs_config ccfg = cfg;
    ccfg.store = sc;
    ccfg.lease_s = 0.001; /* renewed every second, for a millisecond: out of date at once */
    CHECK(sc != NULL && myo_jobs_new(&ccfg, &c) == MYO_OK);
    if (c != NULL) {
        CHECK(myo_jobs_submit(b, "{\"s\":5}", 7, 5, "", NULL, &jb) == MYO_SUBMIT_OK);
        char id5[MYO_JOB_ID_LEN + 1];
        snprintf(id5, sizeof id5, "%s", jb != NULL ? myo_job_id(jb) : "");
        myo_jobs_unref(b, jb);
        struct myo_job *tc = myo_jobs_take(c, &req, &limit, &serial);
        CHECK(tc != NULL && strcmp(myo_job_id(tc), id5) == 0);
        myo_blob_unref(req);
        /* expired: b queues it again and takes it. Every daemon's lease thread also looks
         * for expired leases once a second, so on a loaded machine a's or b's may have queued
         * it before b's own look (which then finds none): what counts is that b runs it */
        t = NULL;
        for (int tries = 0; tries < 250 && t == NULL; tries++) {
            usleep(20000);
            CHECK(myo_jobs_recover(b, &q, &rq, &f, &err) == MYO_OK && rq <= 1);
            t = myo_jobs_take(b, &req, &limit, &serial);
        }
        CHECK(t != NULL && strcmp(myo_job_id(t), id5) == 0);
        if (t != NULL)
            myo_blob_unref(req);
        if (tc != NULL && t != NULL) {
            myo_jobs_finish(c, tc, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{\"r\":50}", 8);
            myo_jobs_save(c);
            uint64_t after = 0;
            struct myo_event ev;
            int finals = 0, rc;
            while ((rc = myo_jobs_next_event(c, tc, after, 0.6, &ev)) == 1) {
                finals += ev.final;
                after = ev.seq;
                myo_blob_unref(ev.json);
            }
            CHECK(rc == 0 && finals == 0); /* c shows no end of its run ... */
            myo_jobs_view(c, tc, &v);
            CHECK(v.status == MYO_JOB_RUNNING && v.result == NULL); /* ... it runs on b */
            myo_job_view_deinit(&v);
            myo_jobs_finish(b, t, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{\"r\":51}", 8);
            myo_jobs_save(b);
            /* ... and then b's end, once */
            while ((rc = myo_jobs_next_event(c, tc, after, 5, &ev)) == 1) {
                finals += ev.final;
                if (ev.final)
                    CHECK(strstr(ev.json->text, "{\"r\":51}") != NULL);
                after = ev.seq;
                myo_blob_unref(ev.json);
            }
            CHECK(rc == -1 && finals == 1);
            CHECK(myo_store_get(sb, id5, &got5, &err) == MYO_OK && got5 != NULL);
            if (got5 != NULL) {
                int stored = 0;
                for (int i = 0; i < got5->n_events; i++)
                    stored += got5->events[i].type >= MYO_EVENT_RESULT;
                CHECK(got5->status == MYO_JOB_SUCCEEDED && got5->attempts == 2 && stored == 1);
                myo_store_record_free(got5);
            }
        }
        myo_jobs_unref(c, tc);
        myo_jobs_unref(b, t);
        myo_jobs_free(c);
    }
    myo_store_close(sc);

    /* a dies while it runs a job: b takes it over once the lease runs out */
    CHECK(myo_jobs_submit(b, "{\"s\":4}", 7, 5, "", NULL, &jb) == MYO_SUBMIT_OK);
    char id4[MYO_JOB_ID_LEN + 1];
    snprintf(id4, sizeof id4, "%s", jb != NULL ? myo_job_id(jb) : "");
    myo_jobs_unref(b, jb);
    t = myo_jobs_take(a, &req, &limit, &serial);
    CHECK(t != NULL && strcmp(myo_job_id(t), id4) == 0);
    myo_blob_unref(req);
    myo_jobs_unref(a, t);
    myo_jobs_free(a); /* no drain, no more renewals: as if the process had died */
    myo_store_close(sa);
    t = NULL;
    for (int i = 0; i < 200 && t == NULL; i++) {
        usleep(50000);
        t = myo_jobs_take(b, &req, &limit, &serial);
    }
    CHECK(t != NULL && strcmp(myo_job_id(t), id4) == 0);
    if (t != NULL) {
        myo_blob_unref(req);
        myo_jobs_view(b, t, &v);
        CHECK(v.attempts == 2 && v.status == MYO_JOB_RUNNING);
        myo_job_view_deinit(&v);
        myo_jobs_finish(b, t, MYO_JOB_SUCCEEDED, MYO_REASON_NONE, NULL, "{\"r\":4}", 7);
        myo_jobs_save(b);
        myo_jobs_unref(b, t);
    }
    struct myo_store_record *got = NULL;
    CHECK(myo_store_get(sb, id4, &got, &err) == MYO_OK && got != NULL);
    if (got != NULL) {
        int finals = 0;
        for (int i = 0; i < got->n_events; i++)
            finals += got->events[i].type >= MYO_EVENT_RESULT;
        CHECK(got->status == MYO_JOB_SUCCEEDED && got->attempts == 2 && finals == 1);
        myo_store_record_free(got);
    }
    myo_jobs_free(b);
    myo_store_close(sb);
}

int main(int argc, char **argv)
{
    myo_log_set_level(MYO_LOG_ERROR);
    if (argc > 2 || (argc == 2 && !myo_store_url_is_pg(argv[1]))) {
        fprintf(stderr, "usage: test_store [POSTGRESQL-URL]\n");
        return 99;
    }
    url = argc == 2 ? argv[1] : NULL;
    if (url != NULL && setenv("MYO_TEST_STORE_URL", url, 1) != 0)
        return 99;
    if (mkdtemp(dir) == NULL)
        return 1;
    test_store();
    if (url == NULL) {
        test_table_recovery();
    } else {
        test_pg_password();
        test_pg_restart();
        test_pg_claims();
        test_table_shared();
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    CHECK(system(cmd) == 0);
    CHECK_DONE();
}
