/* src/store/store_sqlite.c — the job store on SQLite (see store.h).
 *
 * DESIGN: the only file that includes sqlite3.h. One database file, DIR/myoshare.db, in WAL
 * mode with synchronous=FULL: a commit returns once the WAL is on disk, so a job answered 202
 * survives a crash of the daemon or of the machine. One connection, serialized by a mutex
 * (SQLite would serialize the writers anyway; one connection keeps the prepared statements
 * simple), busy_timeout for another process (sqlite3 .backup) holding the lock. The schema
 * carries a version in PRAGMA user_version: 0 on a new file (the schema is created), 1 is
 * this code, anything else is refused at open. Open also writes (the meta row), so that a
 * read-only or full data directory is an error at start rather than at the first submit.
 * Tables: jobs (one row per job, `seq` its submission order) and events (job_id, seq) with
 * ON DELETE CASCADE; the idempotency key is the partial unique index jobs_idem. The default
 * backend of store.c, chosen when the store's config has no url.
 */
#include "store_backend.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define BUSY_TIMEOUT_MS 5000

struct sqlite_store {
    sqlite3 *db;
    int lock_fd; /* DIR/myoshare.lock, flock()ed: one daemon per data directory */
    pthread_mutex_t lock;
    char path[PATH_MAX];
};

static const char schema_sql[] =
    "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL) WITHOUT ROWID;"
    "CREATE TABLE jobs ("
    " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
    " id TEXT NOT NULL UNIQUE,"
    " owner TEXT NOT NULL DEFAULT '',"
    " idem_key TEXT,"
    " request TEXT NOT NULL,"
    " status TEXT NOT NULL,"
    " reason TEXT NOT NULL DEFAULT 'none',"
    " message TEXT NOT NULL DEFAULT '',"
    " attempts INTEGER NOT NULL DEFAULT 0,"
    " created_at REAL NOT NULL,"
    " started_at REAL,"
    " finished_at REAL,"
    " time_limit_s REAL NOT NULL,"
    " cancel_requested INTEGER NOT NULL DEFAULT 0,"
    " iterations INTEGER NOT NULL DEFAULT 0,"
    " progress TEXT,"
    " result TEXT,"
    " seq_reserved INTEGER NOT NULL DEFAULT 0);"
    "CREATE UNIQUE INDEX jobs_idem ON jobs (owner, idem_key) WHERE idem_key IS NOT NULL;"
    "CREATE INDEX jobs_finished ON jobs (finished_at) WHERE finished_at IS NOT NULL;"
    "CREATE INDEX jobs_pending ON jobs (status, seq);"
    "CREATE TABLE events ("
    " job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,"
    " seq INTEGER NOT NULL,"
    " type TEXT NOT NULL,"
    " json TEXT NOT NULL,"
    " PRIMARY KEY (job_id, seq)) WITHOUT ROWID;";

static enum myo_status db_error(struct sqlite_store *s, struct myo_error *err, const char *what)
{
    return myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: %s: %s", s->path, what,
                         sqlite3_errmsg(s->db));
}

static int exec(struct sqlite_store *s, const char *sql)
{
    return sqlite3_exec(s->db, sql, NULL, NULL, NULL);
}

static bool begin(struct sqlite_store *s, struct myo_error *err)
{
    if (exec(s, "BEGIN IMMEDIATE") == SQLITE_OK)
        return true;
    db_error(s, err, "begin");
    return false;
}

static enum myo_status commit(struct sqlite_store *s, struct myo_error *err)
{
    if (exec(s, "COMMIT") == SQLITE_OK)
        return MYO_OK;
    enum myo_status st = db_error(s, err, "commit");
    exec(s, "ROLLBACK");
    return st;
}

static enum myo_status rollback(struct sqlite_store *s, struct myo_error *err, const char *what)
{
    enum myo_status st = db_error(s, err, what);
    exec(s, "ROLLBACK");
    return st;
}

static sqlite3_stmt *prepare(struct sqlite_store *s, const char *sql)
{
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(s->db, sql, -1, &st, NULL) != SQLITE_OK)
        return NULL;
    return st;
}

/* Runs a statement that returns no rows; true on success. Finalizes it. */
static bool run(sqlite3_stmt *st)
{
    if (st == NULL)
        return false;
    int rc = sqlite3_step(st);
    sqlite3_finalize(st);
    return rc == SQLITE_DONE;
}

static void bind_text(sqlite3_stmt *st, int i, const char *text, size_t len)
{
    if (text == NULL)
        sqlite3_bind_null(st, i);
    else
        sqlite3_bind_text(st, i, text, (int)len, SQLITE_STATIC);
}

static void bind_time(sqlite3_stmt *st, int i, double t)
{
    if (t > 0)
        sqlite3_bind_double(st, i, t);
    else
        sqlite3_bind_null(st, i);
}

static bool insert_events(struct sqlite_store *s, const char *id, const struct myo_store_event *ev,
                          int n)
{
    if (n == 0)
        return true;
    sqlite3_stmt *st =
        prepare(s, "INSERT OR IGNORE INTO events (job_id, seq, type, json) VALUES (?,?,?,?)");
    if (st == NULL)
        return false;
    bool ok = true;
    for (int i = 0; i < n && ok; i++) {
        sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
        sqlite3_bind_int64(st, 2, (sqlite3_int64)ev[i].seq);
        sqlite3_bind_text(st, 3, myo_event_type_str(ev[i].type), -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 4, ev[i].json, (int)ev[i].len, SQLITE_STATIC);
        ok = sqlite3_step(st) == SQLITE_DONE;
        sqlite3_reset(st);
        sqlite3_clear_bindings(st);
    }
    sqlite3_finalize(st);
    return ok;
}

/* ---- open ---- */

static enum myo_status open_db(struct sqlite_store *s, struct myo_error *err)
{
    int rc = sqlite3_open_v2(
        s->path, &s->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK)
        return db_error(s, err, "cannot open");
    sqlite3_extended_result_codes(s->db, 1);
    sqlite3_busy_timeout(s->db, BUSY_TIMEOUT_MS);
    /* journal_mode answers a row: run it as a query to see the mode we got */
    sqlite3_stmt *st = prepare(s, "PRAGMA journal_mode=WAL");
    if (st == NULL)
        return db_error(s, err, "cannot set WAL mode");
    rc = sqlite3_step(st);
    bool wal = rc == SQLITE_ROW && strcmp((const char *)sqlite3_column_text(st, 0), "wal") == 0;
    sqlite3_finalize(st);
    if (!wal)
        return db_error(s, err, "cannot switch to WAL mode (read-only or full?)");
    if (exec(s, "PRAGMA synchronous=FULL") != SQLITE_OK ||
        exec(s, "PRAGMA foreign_keys=ON") != SQLITE_OK)
        return db_error(s, err, "cannot set pragmas");

    st = prepare(s, "PRAGMA user_version");
    if (st == NULL || sqlite3_step(st) != SQLITE_ROW) {
        sqlite3_finalize(st);
        return db_error(s, err, "cannot read the schema version");
    }
    int version = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    if (version != 0 && version != MYO_STORE_SCHEMA_VERSION)
        return myo_error_set(err, MYO_E_UNSUPPORTED, "",
                             "job store %s has schema version %d; this myoshared knows version "
                             "%d only (a newer daemon wrote it?): refusing to touch it",
                             s->path, version, MYO_STORE_SCHEMA_VERSION);
    if (!begin(s, err))
        return MYO_E_INTERNAL;
    if (version == 0) {
        char sql[sizeof schema_sql + 64];
        snprintf(sql, sizeof sql, "%sPRAGMA user_version=%d;", schema_sql,
                 MYO_STORE_SCHEMA_VERSION);
        if (exec(s, sql) != SQLITE_OK)
            return rollback(s, err, "cannot create the schema");
    }
    /* a write at every start: a store we cannot write to fails now, not at the first job */
    char when[32];
    snprintf(when, sizeof when, "%ld", (long)time(NULL));
    st = prepare(s, "INSERT OR REPLACE INTO meta (key, value) VALUES ('opened_at', ?)");
    if (st != NULL)
        sqlite3_bind_text(st, 1, when, -1, SQLITE_TRANSIENT);
    if (!run(st))
        return rollback(s, err, "cannot write");
    return commit(s, err);
}

static void sq_close(void *b);
static const struct myo_store_ops sqlite_ops;

enum myo_status myo_store_sqlite_open(const char *dir, void **b, const struct myo_store_ops **ops,
                                      struct myo_error *err)
{
    if (mkdir(dir, 0700) != 0 && errno != EEXIST)
        return myo_error_set(err, MYO_E_INTERNAL, "", "cannot create the data directory %s: %s",
                             dir, strerror(errno));
    struct stat sb;
    if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return myo_error_set(err, MYO_E_INTERNAL, "", "the data directory %s is not a directory",
                             dir);
    /* SQLite needs to create the -wal and -shm files next to the database */
    if (access(dir, W_OK | X_OK) != 0)
        return myo_error_set(err, MYO_E_INTERNAL, "", "cannot write to the data directory %s: %s",
                             dir, strerror(errno));
    struct sqlite_store *s = calloc(1, sizeof *s);
    if (s == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    s->lock_fd = -1;
    if (snprintf(s->path, sizeof s->path, "%s/myoshare.db", dir) >= (int)sizeof s->path) {
        free(s);
        return myo_error_set(err, MYO_E_INTERNAL, "", "the data directory path is too long");
    }
    pthread_mutex_init(&s->lock, NULL);
    /* two daemons on one store would both recover, and run, the same jobs */
    char lock_path[PATH_MAX];
    snprintf(lock_path, sizeof lock_path, "%s/myoshare.lock", dir);
    s->lock_fd = open(lock_path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (s->lock_fd < 0 || flock(s->lock_fd, LOCK_EX | LOCK_NB) != 0) {
        bool busy = s->lock_fd >= 0 && errno == EWOULDBLOCK;
        myo_error_set(err, MYO_E_INTERNAL, "", "%s %s: %s",
                      busy ? "another myoshared uses" : "cannot lock", lock_path,
                      busy ? "one daemon per data directory" : strerror(errno));
        sq_close(s);
        return MYO_E_INTERNAL;
    }
    enum myo_status st = open_db(s, err);
    if (st != MYO_OK) {
        sq_close(s);
        return st;
    }
    *b = s;
    *ops = &sqlite_ops;
    return MYO_OK;
}

static void sq_close(void *b)
{
    struct sqlite_store *s = b;
    if (s == NULL)
        return;
    if (s->db != NULL)
        sqlite3_close(s->db); /* checkpoints the WAL when it is the last connection */
    if (s->lock_fd >= 0)
        close(s->lock_fd);
    pthread_mutex_destroy(&s->lock);
    free(s);
}

static const char *sq_location(const void *b)
{
    const struct sqlite_store *s = b;
    return s->path;
}

/* ---- writes ---- */

/* The job that holds the owner's key (lock held): SAME or CONFLICT with *existing, ABSENT,
 * or FAILED when the lookup failed. */
static enum myo_store_insert key_lookup(struct sqlite_store *s, const struct myo_store_record *r,
                                        char existing[MYO_JOB_ID_LEN + 1])
{
    sqlite3_stmt *st = prepare(s, "SELECT id, request FROM jobs WHERE owner=? AND idem_key=?");
    if (st == NULL)
        return MYO_STORE_FAILED;
    enum myo_store_insert out = MYO_STORE_ABSENT;
    sqlite3_bind_text(st, 1, r->owner, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, r->idem_key, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        snprintf(existing, MYO_JOB_ID_LEN + 1, "%s", (const char *)sqlite3_column_text(st, 0));
        const void *req = sqlite3_column_blob(st, 1);
        size_t n = (size_t)sqlite3_column_bytes(st, 1);
        out = n == r->request_len && memcmp(req, r->request, n) == 0 ? MYO_STORE_SAME
                                                                     : MYO_STORE_CONFLICT;
    } else if (rc != SQLITE_DONE) {
        out = MYO_STORE_FAILED;
    }
    sqlite3_finalize(st);
    return out;
}

static enum myo_store_insert sq_find_key(void *b, const struct myo_store_record *r,
                                         char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    struct sqlite_store *s = b;
    pthread_mutex_lock(&s->lock);
    enum myo_store_insert out = key_lookup(s, r, existing);
    if (out == MYO_STORE_FAILED)
        db_error(s, err, "idempotency lookup");
    pthread_mutex_unlock(&s->lock);
    return out;
}

static enum myo_store_insert sq_insert(void *b, const struct myo_store_record *r,
                                       char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    struct sqlite_store *s = b;
    enum myo_store_insert out = MYO_STORE_FAILED;
    pthread_mutex_lock(&s->lock);
    if (!begin(s, err))
        goto done;
    if (r->idem_key != NULL) {
        enum myo_store_insert k = key_lookup(s, r, existing);
        if (k == MYO_STORE_FAILED) {
            rollback(s, err, "idempotency lookup");
            goto done;
        }
        if (k != MYO_STORE_ABSENT) {
            out = k;
            exec(s, "ROLLBACK");
            goto done;
        }
    }
    sqlite3_stmt *st = prepare(s, "INSERT INTO jobs (id, owner, idem_key, request, status, "
                                  "created_at, time_limit_s, seq_reserved) VALUES "
                                  "(?,?,?,?,?,?,?,?)");
    if (st != NULL) {
        sqlite3_bind_text(st, 1, r->id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, r->owner, -1, SQLITE_STATIC);
        bind_text(st, 3, r->idem_key, r->idem_key != NULL ? strlen(r->idem_key) : 0);
        sqlite3_bind_text(st, 4, r->request, (int)r->request_len, SQLITE_STATIC);
        sqlite3_bind_text(st, 5, myo_job_status_str(r->status), -1, SQLITE_STATIC);
        sqlite3_bind_double(st, 6, r->created_at);
        sqlite3_bind_double(st, 7, r->time_limit_s);
        sqlite3_bind_int64(st, 8, (sqlite3_int64)r->seq_reserved);
    }
    if (!run(st) || !insert_events(s, r->id, r->events, r->n_events)) {
        rollback(s, err, "cannot insert the job");
        goto done;
    }
    if (commit(s, err) == MYO_OK)
        out = MYO_STORE_INSERTED;
done:
    pthread_mutex_unlock(&s->lock);
    return out;
}

static enum myo_status sq_started(void *b, const char *id, double started_at, int attempts,
                                  uint64_t seq_reserved, const struct myo_store_event *event,
                                  struct myo_error *err)
{
    struct sqlite_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!begin(s, err))
        goto done;
    sqlite3_stmt *st = prepare(s, "UPDATE jobs SET status='running', started_at=?, attempts=?, "
                                  "seq_reserved=max(seq_reserved, ?) WHERE id=?");
    if (st != NULL) {
        sqlite3_bind_double(st, 1, started_at);
        sqlite3_bind_int(st, 2, attempts);
        sqlite3_bind_int64(st, 3, (sqlite3_int64)seq_reserved);
        sqlite3_bind_text(st, 4, id, -1, SQLITE_STATIC);
    }
    if (!run(st) || !insert_events(s, id, event, event != NULL ? 1 : 0)) {
        rollback(s, err, "cannot record the start");
        goto done;
    }
    rc = commit(s, err);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* One UPDATE of a job, in its own transaction. */
static enum myo_status update1(struct sqlite_store *s, const char *sql, const char *id, int64_t v,
                               bool with_v, struct myo_error *err, const char *what)
{
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    sqlite3_stmt *st = prepare(s, sql);
    if (st != NULL) {
        int i = 1;
        if (with_v)
            sqlite3_bind_int64(st, i++, (sqlite3_int64)v);
        sqlite3_bind_text(st, i, id, -1, SQLITE_STATIC);
    }
    rc = run(st) ? MYO_OK : db_error(s, err, what);
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status sq_reserve(void *b, const char *id, uint64_t seq_reserved,
                                  struct myo_error *err)
{
    struct sqlite_store *s = b;
    return update1(s, "UPDATE jobs SET seq_reserved=max(seq_reserved, ?) WHERE id=?", id,
                   (int64_t)seq_reserved, true, err, "cannot reserve event numbers");
}

static enum myo_status sq_requeue(void *b, const char *id, int attempts, struct myo_error *err)
{
    struct sqlite_store *s = b;
    return update1(s,
                   "UPDATE jobs SET status='queued', attempts=? WHERE id=? AND finished_at IS NULL",
                   id, attempts, true, err, "cannot re-queue the job");
}

static enum myo_status sq_cancel(void *b, const char *id, struct myo_error *err)
{
    struct sqlite_store *s = b;
    return update1(s, "UPDATE jobs SET cancel_requested=1 WHERE id=?", id, 0, false, err,
                   "cannot record the cancel");
}

static enum myo_status sq_finish(void *b, const struct myo_store_record *r, struct myo_error *err)
{
    struct sqlite_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!begin(s, err))
        goto done;
    sqlite3_stmt *st = prepare(s, "UPDATE jobs SET status=?, reason=?, message=?, finished_at=?, "
                                  "started_at=coalesce(?, started_at), cancel_requested=?, "
                                  "iterations=?, progress=?, result=? WHERE id=?");
    if (st != NULL) {
        sqlite3_bind_text(st, 1, myo_job_status_str(r->status), -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, myo_job_reason_str(r->reason), -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 3, r->message != NULL ? r->message : "", -1, SQLITE_STATIC);
        sqlite3_bind_double(st, 4, r->finished_at);
        bind_time(st, 5, r->started_at);
        sqlite3_bind_int(st, 6, r->cancel_requested);
        sqlite3_bind_int64(st, 7, r->iterations);
        bind_text(st, 8, r->progress, r->progress_len);
        bind_text(st, 9, r->result, r->result_len);
        sqlite3_bind_text(st, 10, r->id, -1, SQLITE_STATIC);
    }
    bool ok = run(st) && sqlite3_changes(s->db) == 1;
    if (!ok || !insert_events(s, r->id, r->events, r->n_events)) {
        if (ok)
            rollback(s, err, "cannot record the events");
        else
            rollback(s, err, "cannot record the final state");
        goto done;
    }
    rc = commit(s, err);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* ---- reads ---- */

static char *dup_column(sqlite3_stmt *st, int i, size_t *len)
{
    if (sqlite3_column_type(st, i) == SQLITE_NULL) {
        if (len != NULL)
            *len = 0;
        return NULL;
    }
    const unsigned char *t = sqlite3_column_text(st, i);
    size_t n = (size_t)sqlite3_column_bytes(st, i);
    char *out = malloc(n + 1);
    if (out != NULL) {
        memcpy(out, t != NULL ? (const char *)t : "", n);
        out[n] = '\0';
    }
    if (len != NULL)
        *len = n;
    return out;
}

#define JOB_COLUMNS                                                                                \
    "id, owner, idem_key, request, status, reason, message, attempts, created_at, "                \
    "coalesce(started_at, 0), coalesce(finished_at, 0), time_limit_s, cancel_requested, "          \
    "iterations, progress, result, seq_reserved"

/* A record from a row of JOB_COLUMNS and its events; NULL when out of memory or corrupt. */
static struct myo_store_record *read_record(struct sqlite_store *s, sqlite3_stmt *st)
{
    struct myo_store_record *r = calloc(1, sizeof *r);
    if (r == NULL)
        return NULL;
    snprintf(r->id, sizeof r->id, "%s", (const char *)sqlite3_column_text(st, 0));
    r->owner = dup_column(st, 1, NULL);
    r->idem_key = dup_column(st, 2, NULL);
    r->request = dup_column(st, 3, &r->request_len);
    int status = myo_store_parse_status((const char *)sqlite3_column_text(st, 4));
    r->reason =
        (enum myo_job_reason)myo_store_parse_reason((const char *)sqlite3_column_text(st, 5));
    r->message = dup_column(st, 6, NULL);
    r->attempts = sqlite3_column_int(st, 7);
    r->created_at = sqlite3_column_double(st, 8);
    r->started_at = sqlite3_column_double(st, 9);
    r->finished_at = sqlite3_column_double(st, 10);
    r->time_limit_s = sqlite3_column_double(st, 11);
    r->cancel_requested = sqlite3_column_int(st, 12) != 0;
    r->iterations = (long)sqlite3_column_int64(st, 13);
    r->progress = dup_column(st, 14, &r->progress_len);
    r->result = dup_column(st, 15, &r->result_len);
    r->seq_reserved = (uint64_t)sqlite3_column_int64(st, 16);
    if (status < 0 || r->owner == NULL || r->request == NULL || r->message == NULL) {
        myo_store_record_free(r);
        return NULL;
    }
    r->status = (enum myo_job_status)status;

    sqlite3_stmt *es = prepare(s, "SELECT seq, type, json FROM events WHERE job_id=? ORDER BY seq");
    if (es == NULL) {
        myo_store_record_free(r);
        return NULL;
    }
    sqlite3_bind_text(es, 1, r->id, -1, SQLITE_STATIC);
    int cap = 0, rc;
    struct myo_store_event *ev = NULL;
    bool ok = true;
    while (ok && (rc = sqlite3_step(es)) == SQLITE_ROW) {
        int type = myo_store_parse_event((const char *)sqlite3_column_text(es, 1));
        if (type < 0)
            continue;
        if (r->n_events == cap) {
            cap = cap == 0 ? 16 : cap * 2;
            struct myo_store_event *n = realloc(ev, (size_t)cap * sizeof *n);
            if (n == NULL) {
                ok = false;
                break;
            }
            ev = n;
        }
        struct myo_store_event *e = &ev[r->n_events];
        e->seq = (uint64_t)sqlite3_column_int64(es, 0);
        e->type = (enum myo_event_type)type;
        e->json = dup_column(es, 2, &e->len);
        if (e->json == NULL)
            ok = false;
        else
            r->n_events++;
    }
    sqlite3_finalize(es);
    r->events = ev;
    if (!ok) {
        myo_store_record_free(r);
        return NULL;
    }
    return r;
}

static enum myo_status sq_load_pending(void *b,
                                       void (*fn)(void *user, const struct myo_store_record *rec),
                                       void *user, struct myo_error *err)
{
    struct sqlite_store *s = b;
    enum myo_status rc = MYO_OK;
    pthread_mutex_lock(&s->lock);
    sqlite3_stmt *st = prepare(s, "SELECT " JOB_COLUMNS " FROM jobs WHERE finished_at IS NULL "
                                  "ORDER BY seq");
    if (st == NULL) {
        rc = db_error(s, err, "cannot read the pending jobs");
        goto done;
    }
    int step;
    while ((step = sqlite3_step(st)) == SQLITE_ROW) {
        struct myo_store_record *r = read_record(s, st);
        if (r == NULL) {
            rc = myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: an unreadable job row",
                               s->path);
            break;
        }
        fn(user, r);
        myo_store_record_free(r);
    }
    if (rc == MYO_OK && step != SQLITE_DONE)
        rc = db_error(s, err, "cannot read the pending jobs");
    sqlite3_finalize(st);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status sq_get(void *b, const char *id, const char *owner,
                              struct myo_store_record **out, struct myo_error *err)
{
    struct sqlite_store *s = b;
    *out = NULL;
    enum myo_status rc = MYO_OK;
    pthread_mutex_lock(&s->lock);
    /* with an owner, another owner's job is not even read: it costs what a missing one does */
    sqlite3_stmt *st =
        prepare(s, owner != NULL ? "SELECT " JOB_COLUMNS " FROM jobs WHERE id=? AND owner=?"
                                 : "SELECT " JOB_COLUMNS " FROM jobs WHERE id=?");
    if (st == NULL) {
        rc = db_error(s, err, "cannot read a job");
        goto done;
    }
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    if (owner != NULL)
        sqlite3_bind_text(st, 2, owner, -1, SQLITE_STATIC);
    int step = sqlite3_step(st);
    if (step == SQLITE_ROW) {
        *out = read_record(s, st);
        if (*out == NULL)
            rc = myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: job %s is unreadable",
                               s->path, id);
    } else if (step != SQLITE_DONE) {
        rc = db_error(s, err, "cannot read a job");
    }
    sqlite3_finalize(st);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* The owner's jobs, newest first (GET /v1/jobs): a scan of the jobs table, which retention
 * bounds (--retain-jobs finished jobs and the live ones). */
static enum myo_status sq_list_owned(void *b, const char *owner, long max,
                                     void (*fn)(void *user, const struct myo_store_summary *sum),
                                     void *user, struct myo_error *err)
{
    struct sqlite_store *s = b;
    enum myo_status rc = MYO_OK;
    pthread_mutex_lock(&s->lock);
    sqlite3_stmt *st = prepare(s, "SELECT id, status, created_at, coalesce(started_at, 0), "
                                  "coalesce(finished_at, 0) FROM jobs WHERE owner=? "
                                  "ORDER BY seq DESC LIMIT ?");
    if (st == NULL) {
        rc = db_error(s, err, "cannot list the jobs");
        goto done;
    }
    sqlite3_bind_text(st, 1, owner, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, max);
    int step;
    while ((step = sqlite3_step(st)) == SQLITE_ROW) {
        struct myo_store_summary sum;
        const char *id = (const char *)sqlite3_column_text(st, 0);
        const char *status = (const char *)sqlite3_column_text(st, 1);
        int code = status != NULL ? myo_store_parse_status(status) : -1;
        if (id == NULL || strlen(id) != MYO_JOB_ID_LEN || code < 0)
            continue; /* a row of no job this daemon knows: not listed */
        memcpy(sum.id, id, MYO_JOB_ID_LEN + 1);
        sum.status = (enum myo_job_status)code;
        sum.created_at = sqlite3_column_double(st, 2);
        sum.started_at = sqlite3_column_double(st, 3);
        sum.finished_at = sqlite3_column_double(st, 4);
        fn(user, &sum);
    }
    if (step != SQLITE_DONE)
        rc = db_error(s, err, "cannot list the jobs");
    sqlite3_finalize(st);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status sq_prune(void *b, double now, double max_age_s, long max_finished,
                                void (*fn)(void *user, const char *id), void *user, long *deleted,
                                struct myo_error *err)
{
    struct sqlite_store *s = b;
    *deleted = 0;
    char(*ids)[MYO_JOB_ID_LEN + 1] = NULL;
    long n = 0, cap = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!begin(s, err))
        goto done;
    sqlite3_stmt *st = prepare(s, "DELETE FROM jobs WHERE finished_at IS NOT NULL AND "
                                  "(finished_at < ? OR seq NOT IN (SELECT seq FROM jobs WHERE "
                                  "finished_at IS NOT NULL ORDER BY finished_at DESC, seq DESC "
                                  "LIMIT ?)) RETURNING id");
    if (st == NULL) {
        rollback(s, err, "cannot prune");
        goto done;
    }
    sqlite3_bind_double(st, 1, now - max_age_s);
    sqlite3_bind_int64(st, 2, max_finished);
    int step;
    bool ok = true;
    while ((step = sqlite3_step(st)) == SQLITE_ROW) {
        if (n == cap) {
            cap = cap == 0 ? 64 : cap * 2;
            void *p = realloc(ids, (size_t)cap * sizeof *ids);
            if (p == NULL) {
                ok = false;
                break;
            }
            ids = p;
        }
        snprintf(ids[n++], MYO_JOB_ID_LEN + 1, "%s", (const char *)sqlite3_column_text(st, 0));
    }
    sqlite3_finalize(st);
    if (!ok || (step != SQLITE_DONE && step != SQLITE_ROW)) {
        rollback(s, err, "cannot prune");
        goto done;
    }
    rc = commit(s, err);
done:
    pthread_mutex_unlock(&s->lock);
    if (rc == MYO_OK) {
        *deleted = n;
        for (long i = 0; fn != NULL && i < n; i++)
            fn(user, ids[i]);
    }
    free(ids);
    return rc;
}

static enum myo_status sq_rewrite_requests(void *b,
                                           char *(*fn)(void *user, const char *request, size_t len),
                                           void *user, long *rewritten, struct myo_error *err)
{
    struct sqlite_store *s = b;
    *rewritten = 0;
    long n = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!begin(s, err))
        goto done;
    sqlite3_stmt *sel = prepare(s, "SELECT id, request FROM jobs WHERE idem_key IS NOT NULL");
    if (sel == NULL) {
        rollback(s, err, "cannot read the stored requests");
        goto done;
    }
    int step = SQLITE_ERROR;
    bool ok = true;
    while (ok && (step = sqlite3_step(sel)) == SQLITE_ROW) {
        const char *req = (const char *)sqlite3_column_blob(sel, 1);
        size_t len = (size_t)sqlite3_column_bytes(sel, 1);
        char *now = req != NULL ? fn(user, req, len) : NULL;
        if (now != NULL && (strlen(now) != len || memcmp(now, req, len) != 0)) {
            sqlite3_stmt *up = prepare(s, "UPDATE jobs SET request=? WHERE id=?");
            if (up != NULL) {
                sqlite3_bind_text(up, 1, now, -1, SQLITE_STATIC);
                sqlite3_bind_text(up, 2, (const char *)sqlite3_column_text(sel, 0), -1,
                                  SQLITE_TRANSIENT);
            }
            ok = run(up);
            n++;
        }
        free(now);
    }
    sqlite3_finalize(sel);
    if (!ok || step != SQLITE_DONE) {
        rollback(s, err, "cannot rewrite the stored requests");
        goto done;
    }
    rc = commit(s, err);
done:
    pthread_mutex_unlock(&s->lock);
    if (rc == MYO_OK)
        *rewritten = n;
    return rc;
}

static const struct myo_store_ops sqlite_ops = {
    .close = sq_close,
    .location = sq_location,
    .insert = sq_insert,
    .find_key = sq_find_key,
    .started = sq_started,
    .reserve = sq_reserve,
    .requeue = sq_requeue,
    .cancel = sq_cancel,
    .finish = sq_finish,
    .load_pending = sq_load_pending,
    .get = sq_get,
    .list_owned = sq_list_owned,
    .prune = sq_prune,
    .rewrite_requests = sq_rewrite_requests,
};
