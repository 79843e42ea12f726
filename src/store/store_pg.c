/* src/store/store_pg.c — the job store on PostgreSQL (see store.h).
 *
 * DESIGN: the only file that includes libpq-fe.h. One connection to the database named by a
 * connection string (a URI or libpq's keyword=value form; what it leaves out comes from the
 * PG* environment variables and ~/.pgpass), serialized by a mutex like the SQLite backend:
 * each function takes the mutex, checks the connection, runs its statements and returns.
 * Every value travels as a parameter of PQexecParams; the SQL text is constant (or, for the
 * events, a constant pattern of placeholders), never built from values. The schema is
 * versioned in meta.schema_version: at open, in one transaction, a database without the
 * tables gets them, an older schema gets the migrations it lacks, a newer one is refused.
 * Open also writes (meta.opened_at), so that a read-only database or a role without the
 * rights is an error at start rather than at the first submit. The tables are those of
 * store_sqlite.c with PostgreSQL's types: jobs (seq its submission order, an identity) and
 * events (job_id, seq) with ON DELETE CASCADE; the idempotency key is the partial unique
 * index jobs_idem, and an insert that meets it (ON CONFLICT DO NOTHING) reads the key's job.
 * Several daemons share one database (issue 21): the queue is the jobs table itself. A daemon
 * claims the oldest queued job in one statement (claim: UPDATE ... WHERE seq = (SELECT ...
 * FOR UPDATE SKIP LOCKED LIMIT 1)), so that two claimers never get the same row and never
 * wait for each other; the row then carries lease_owner (the daemon's id) and lease_until
 * (epoch seconds of the server's clock, so that the daemons' clocks need not agree). The
 * owner renews its leases in one UPDATE (renew), which also returns their cancel flags; any
 * daemon puts the jobs whose lease ran out back in the queue, or takes over those that may
 * not run again to end them (expire); a final write carries the owner and is refused when the
 * lease went elsewhere (finish_leased), so only one run of a job ever writes its end. Every
 * change that adds to the queue (insert, requeue, expire) sends NOTIFY myoshare_queue in its
 * transaction; a second connection, used by one thread only (wait), LISTENs on it.
 * Round trips: each write a job needs is one statement (a data-modifying WITH: the row, its
 * events as a VALUES list, the NOTIFY), so one round trip and one implicit transaction: the
 * submit, the claim (which is also the start, and returns the job's events), the final write
 * and the progress; only a write with more events than one statement carries
 * (EVENTS_PER_INSERT) is a transaction of several. Each connection compresses what it
 * writes with lz4 (session_setup). docs/performance.md has what this saved.
 * Durability is the server's: with its default
 * synchronous_commit=on a COMMIT returns once the WAL is flushed, so 202 still means stored.
 * A lost connection (server restart, network) fails the call in progress with the server's
 * words in err; the next call reconnects (PQreset) first. A call whose very first statement
 * finds the session gone (the server restarted since the last call; nothing was done yet)
 * reconnects and sends it once more, so a restart between calls costs no failed submit. A
 * COMMIT whose answer is lost may have committed: the caller reports a failure (a submit
 * answers 503) and a retry with the same Idempotency-Key then finds the job. Time stamps are
 * float8, passed as %.17g text, which round-trips a double exactly.
 */
#include "store_backend.h"

#include <libpq-fe.h>
#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CONNECT_TIMEOUT_S "10" /* unless the connection string says otherwise */
#define CHANNEL "myoshare_queue"
/* the server's clock, in the epoch seconds of the other time columns */
#define NOW "extract(epoch from clock_timestamp())"
#define EVENTS_PER_INSERT 256
#define PG_SCHEMA_VERSION MYO_STORE_PG_SCHEMA_VERSION

struct pg_store {
    PGconn *conn;
    bool broken; /* a statement failed for the connection's sake: reconnect before the next */
    pthread_mutex_t lock;
    PGconn *listen; /* LISTENs on CHANNEL; used by wait() alone, from one thread */
    bool listening;
    char location[512];
};

/* migrations[v] brings schema version v to v + 1 */
static const char *const migrations[PG_SCHEMA_VERSION] = {
    "CREATE TABLE meta (key text PRIMARY KEY, value text NOT NULL);"
    "CREATE TABLE jobs ("
    " seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,"
    " id text NOT NULL UNIQUE,"
    " owner text NOT NULL DEFAULT '',"
    " idem_key text,"
    " request text NOT NULL,"
    " status text NOT NULL,"
    " reason text NOT NULL DEFAULT 'none',"
    " message text NOT NULL DEFAULT '',"
    " attempts integer NOT NULL DEFAULT 0,"
    " created_at float8 NOT NULL,"
    " started_at float8,"
    " finished_at float8,"
    " time_limit_s float8 NOT NULL,"
    " cancel_requested boolean NOT NULL DEFAULT false,"
    " iterations bigint NOT NULL DEFAULT 0,"
    " progress text,"
    " result text,"
    " seq_reserved bigint NOT NULL DEFAULT 0);"
    "CREATE UNIQUE INDEX jobs_idem ON jobs (owner, idem_key) WHERE idem_key IS NOT NULL;"
    "CREATE INDEX jobs_finished ON jobs (finished_at) WHERE finished_at IS NOT NULL;"
    "CREATE INDEX jobs_pending ON jobs (seq) WHERE finished_at IS NULL;"
    "CREATE TABLE events ("
    " job_id text NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,"
    " seq bigint NOT NULL,"
    " type text NOT NULL,"
    " json text NOT NULL,"
    " PRIMARY KEY (job_id, seq));",
    /* 2: several daemons on one database. A job running under version 1 (its one daemon
     * dead, or stopped for the upgrade) gets an expired lease: the first expire queues it */
    "ALTER TABLE jobs ADD COLUMN lease_owner text, ADD COLUMN lease_until float8;"
    "UPDATE jobs SET lease_until = 0 WHERE status = 'running';"
    "CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';"
    "CREATE INDEX jobs_leased ON jobs (lease_owner) WHERE status = 'running';",
};

/* ---- errors, connection, statements ---- */

/* The server's or libpq's words, on one line. */
static enum myo_status pg_error(struct pg_store *s, struct myo_error *err, const char *what)
{
    char msg[256];
    snprintf(msg, sizeof msg, "%s", s->conn != NULL ? PQerrorMessage(s->conn) : "out of memory");
    /* "connection to server on socket \"...\" failed: WHY": the place is in the location */
    const char *why = strstr(msg, "\" failed: ");
    if (strncmp(msg, "connection to server", 20) == 0 && why != NULL)
        memmove(msg, why + 10, strlen(why + 10) + 1);
    for (char *p = msg; *p != '\0'; p++)
        if (*p == '\n' || *p == '\t')
            *p = ' ';
    size_t n = strlen(msg);
    while (n > 0 && msg[n - 1] == ' ')
        msg[--n] = '\0';
    return myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: %s: %s", s->location, what,
                         n > 0 ? msg : "unknown error");
}

/* Server notices (a WARNING before an immediate shutdown) would go to stderr, in the middle
 * of the daemon's JSON lines: what matters reaches err through the failed statement. */
static void ignore_notice(void *user, const char *message)
{
    (void)user;
    (void)message;
}

/* The session's settings, after each connect: values are compressed with lz4 (the results
 * are most of the bytes written; pglz, the server's default, cost the server more CPU than
 * all of a small job's statements together: docs/performance.md). A server built without
 * lz4 refuses the setting and keeps pglz: nothing else depends on it. */
static void session_setup(PGconn *conn)
{
    PQclear(PQexec(conn, "SET default_toast_compression = lz4"));
}

/* A usable connection: after a lost one, reconnects. */
static bool connected(struct pg_store *s, struct myo_error *err)
{
    if (PQstatus(s->conn) == CONNECTION_OK && !s->broken)
        return true;
    PQreset(s->conn);
    if (PQstatus(s->conn) != CONNECTION_OK) {
        pg_error(s, err, "cannot reconnect");
        return false;
    }
    session_setup(s->conn);
    s->broken = false;
    return true;
}

/* Statement parameters as text: at most 16, numbers formatted into buf. */
struct params {
    const char *v[16];
    char buf[16][32];
    int n;
};

static void p_text(struct params *p, const char *text)
{
    p->v[p->n++] = text;
}

static void p_double(struct params *p, double x)
{
    snprintf(p->buf[p->n], sizeof p->buf[p->n], "%.17g", x);
    p->v[p->n] = p->buf[p->n];
    p->n++;
}

static void p_time(struct params *p, double t) /* 0: not yet, NULL */
{
    if (t > 0)
        p_double(p, t);
    else
        p_text(p, NULL);
}

static void p_int(struct params *p, long long x)
{
    snprintf(p->buf[p->n], sizeof p->buf[p->n], "%lld", x);
    p->v[p->n] = p->buf[p->n];
    p->n++;
}

/* Runs sql with n parameters (text, unless lens and fmts say otherwise); the result when it
 * succeeded, else NULL (cleared). */
static PGresult *query_with(struct pg_store *s, const char *sql, int n, const char *const *values,
                            const int *lens, const int *fmts)
{
    PGresult *res = PQexecParams(s->conn, sql, n, NULL, values, lens, fmts, 0);
    ExecStatusType st = PQresultStatus(res);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)
        return res;
    /* no SQLSTATE: libpq's own failure (the socket closed); 08: a connection exception;
     * 57P: the server shutting down or restarting. The session is gone in each case. */
    const char *state = res != NULL ? PQresultErrorField(res, PG_DIAG_SQLSTATE) : NULL;
    if (state == NULL || strncmp(state, "08", 2) == 0 || strncmp(state, "57P", 3) == 0 ||
        PQstatus(s->conn) != CONNECTION_OK)
        s->broken = true;
    PQclear(res);
    return NULL;
}

static PGresult *query(struct pg_store *s, const char *sql, int n, const char *const *values)
{
    return query_with(s, sql, n, values, NULL, NULL);
}

/* The first statement of a call, on a connection that was fine at its last use: when the
 * server restarted meanwhile, it fails for that alone, before anything was done, and it is
 * sent once more on a new connection. Only for statements that may run twice. */
static PGresult *first_query(struct pg_store *s, const char *sql, int n, const char *const *values,
                             struct myo_error *err)
{
    PGresult *res = query(s, sql, n, values);
    if (res == NULL && s->broken && connected(s, err))
        res = query(s, sql, n, values);
    return res;
}

static bool run(struct pg_store *s, const char *sql, const struct params *p)
{
    PGresult *res = query(s, sql, p != NULL ? p->n : 0, p != NULL ? p->v : NULL);
    PQclear(res);
    return res != NULL;
}

static bool begin(struct pg_store *s, struct myo_error *err)
{
    myo_error_clear(err);
    PGresult *res = first_query(s, "BEGIN", 0, NULL, err);
    PQclear(res);
    if (res != NULL)
        return true;
    if (err->message[0] == '\0') /* else connected() said why */
        pg_error(s, err, "begin");
    return false;
}

static enum myo_status commit(struct pg_store *s, struct myo_error *err)
{
    /* COMMIT of a transaction that failed answers ROLLBACK, without an error */
    PGresult *res = query(s, "COMMIT", 0, NULL);
    bool ok = res != NULL && strcmp(PQcmdStatus(res), "COMMIT") == 0;
    PQclear(res);
    if (ok)
        return MYO_OK;
    enum myo_status st = pg_error(s, err, "commit");
    run(s, "ROLLBACK", NULL);
    return st;
}

static enum myo_status rollback(struct pg_store *s, struct myo_error *err, const char *what)
{
    enum myo_status st = pg_error(s, err, what);
    run(s, "ROLLBACK", NULL);
    return st;
}

/* The events of a job, EVENTS_PER_INSERT to a statement; those already there are kept. */
static bool insert_events(struct pg_store *s, const char *id, const struct myo_store_event *ev,
                          int n)
{
    if (n == 0)
        return true;
    int chunk = n < EVENTS_PER_INSERT ? n : EVENTS_PER_INSERT;
    const char **v = malloc((size_t)(1 + 3 * chunk) * sizeof *v);
    char(*seq)[24] = malloc((size_t)chunk * sizeof *seq);
    /* "($1,$NNNN,$NNNN,$NNNN)," at most 24 characters a row */
    char *sql = malloc(96 + (size_t)chunk * 24);
    bool ok = v != NULL && seq != NULL && sql != NULL;
    for (int at = 0; ok && at < n; at += chunk) {
        int k = n - at < chunk ? n - at : chunk;
        size_t len = (size_t)sprintf(sql, "INSERT INTO events (job_id, seq, type, json) VALUES ");
        v[0] = id;
        for (int i = 0; i < k; i++) {
            const struct myo_store_event *e = &ev[at + i];
            snprintf(seq[i], sizeof seq[i], "%llu", (unsigned long long)e->seq);
            v[1 + 3 * i] = seq[i];
            v[2 + 3 * i] = myo_event_type_str(e->type);
            v[3 + 3 * i] = e->json;
            len += (size_t)sprintf(sql + len, "%s($1,$%d,$%d,$%d)", i > 0 ? "," : "", 2 + 3 * i,
                                   3 + 3 * i, 4 + 3 * i);
        }
        sprintf(sql + len, " ON CONFLICT DO NOTHING");
        PGresult *res = query(s, sql, 1 + 3 * k, v);
        ok = res != NULL;
        PQclear(res);
    }
    free(sql);
    free(seq);
    free(v);
    return ok;
}

/* A statement with as many parameters as it needs (one job's events as the rows of a
 * VALUES list), so that a write and its events go in one statement: one round trip and one
 * implicit transaction instead of BEGIN, the statements and COMMIT (docs/performance.md). */
struct stmt {
    char *sql;
    size_t len, cap;
    const char **v;
    int *lens, *fmts;
    char (*num)[32];
    int n, max;
};

static bool stmt_init(struct stmt *q, int max_params, size_t sql_cap)
{
    *q = (struct stmt){.cap = sql_cap, .max = max_params};
    q->sql = malloc(sql_cap);
    q->v = calloc((size_t)max_params, sizeof *q->v);
    q->lens = calloc((size_t)max_params, sizeof *q->lens);
    q->fmts = calloc((size_t)max_params, sizeof *q->fmts);
    q->num = calloc((size_t)max_params, sizeof *q->num);
    if (q->sql != NULL)
        q->sql[0] = '\0';
    return q->sql != NULL && q->v != NULL && q->lens != NULL && q->fmts != NULL && q->num != NULL;
}

static void stmt_free(struct stmt *q)
{
    free(q->sql);
    free(q->v);
    free(q->lens);
    free(q->fmts);
    free(q->num);
}

/* Appends SQL text; every caller sizes cap for what it appends (checked, never overrun). */
static void q_sql(struct stmt *q, const char *text)
{
    size_t n = strlen(text);
    if (q->len + n + 1 > q->cap)
        return; /* not reached: the sizes are computed by the callers */
    memcpy(q->sql + q->len, text, n + 1);
    q->len += n;
}

/* A parameter; appends its placeholder ($k, then cast) to the SQL. bytes: a text of len bytes
 * that need not end with a NUL (a job's result is a slice of its final event's text, jobs.c),
 * sent in binary format, which for a text column is its bytes, so that libpq takes len and
 * does not read up to a NUL. NULL is SQL NULL. */
static void q_param(struct stmt *q, const char *value, size_t len, bool bytes, const char *cast)
{
    if (q->n == q->max)
        return;
    q->v[q->n] = value;
    q->lens[q->n] = bytes ? (int)len : 0;
    q->fmts[q->n] = bytes && value != NULL;
    q->n++;
    char ph[48];
    snprintf(ph, sizeof ph, "$%d%s", q->n, cast);
    q_sql(q, ph);
}

static void q_text(struct stmt *q, const char *text, const char *cast)
{
    q_param(q, text, 0, false, cast);
}

static void q_int(struct stmt *q, long long x, const char *cast)
{
    if (q->n == q->max)
        return;
    snprintf(q->num[q->n], sizeof q->num[q->n], "%lld", x);
    q_param(q, q->num[q->n], 0, false, cast);
}

static void q_double(struct stmt *q, double x, const char *cast)
{
    if (q->n == q->max)
        return;
    snprintf(q->num[q->n], sizeof q->num[q->n], "%.17g", x);
    q_param(q, q->num[q->n], 0, false, cast);
}

/* "(VALUES ($a::bigint,$b,$c),...) AS v (seq, type, json)": n events, n > 0; it needs 3 * n
 * parameters and at most EVENT_ROW_SQL * n + 48 bytes of SQL. */
#define EVENT_ROW_SQL 48
static void q_events(struct stmt *q, const struct myo_store_event *ev, int n)
{
    q_sql(q, "(VALUES ");
    for (int i = 0; i < n; i++) {
        q_sql(q, i > 0 ? ",(" : "(");
        q_int(q, (long long)ev[i].seq, "::bigint");
        q_sql(q, ",");
        q_text(q, myo_event_type_str(ev[i].type), "::text");
        q_sql(q, ",");
        q_text(q, ev[i].json, "::text");
        q_sql(q, ")");
    }
    q_sql(q, ") AS v (seq, type, json)");
}

/* The end of a write that updated a job's row in a CTE u (the final state, the progress): its
 * first n events inserted for that row (none when the update matched nothing: the lease went
 * elsewhere), then count(*) of u, 1 when the row was the caller's. */
static void q_events_of_u(struct stmt *q, const struct myo_store_event *ev, int n)
{
    if (n > 0) {
        q_sql(q, ", e AS (INSERT INTO events (job_id, seq, type, json) "
                 "SELECT u.id, v.seq, v.type, v.json FROM u, ");
        q_events(q, ev, n);
        q_sql(q, " ON CONFLICT DO NOTHING)");
    }
    q_sql(q, " SELECT count(*) FROM u");
}

static PGresult *q_run(struct pg_store *s, const struct stmt *q)
{
    return query_with(s, q->sql, q->n, q->v, q->lens, q->fmts);
}

/* q as the first statement of a call (first_query): sent once more on a new connection when
 * the session was gone. err is cleared first and says why when connecting failed. */
static PGresult *q_first(struct pg_store *s, const struct stmt *q, struct myo_error *err)
{
    myo_error_clear(err);
    PGresult *res = q_run(s, q);
    if (res == NULL && s->broken && connected(s, err))
        res = q_run(s, q);
    return res;
}

/* A job's write, q: one statement, sent again on a new connection when the session was gone
 * (q_first), or, when its events take more than one statement (more), the first of a
 * transaction that the caller goes on with. NULL on failure, err set (what failed), the
 * transaction rolled back. The lock is held. */
static PGresult *q_write(struct pg_store *s, const struct stmt *q, bool more, const char *what,
                         struct myo_error *err)
{
    if (!connected(s, err) || (more && !begin(s, err)))
        return NULL;
    PGresult *res = more ? q_run(s, q) : q_first(s, q, err);
    if (res == NULL) {
        if (more)
            rollback(s, err, what);
        else if (err->message[0] == '\0')
            pg_error(s, err, what);
    }
    return res;
}

/* ---- open ---- */

static void pg_close(void *b);
static const struct myo_store_ops pg_ops;

/* postgresql://user@host:port/dbname of the connection: never its password. */
static void set_location(struct pg_store *s)
{
    const char *host = PQhost(s->conn);
    const char *user = PQuser(s->conn), *db = PQdb(s->conn), *port = PQport(s->conn);
    user = user != NULL ? user : "";
    db = db != NULL ? db : "";
    port = port != NULL ? port : "";
    if (host == NULL || host[0] == '\0' || host[0] == '/')
        snprintf(s->location, sizeof s->location, "postgresql://%s@/%s?host=%s&port=%s", user, db,
                 host != NULL ? host : "", port);
    else
        snprintf(s->location, sizeof s->location, "postgresql://%s@%s:%s/%s", user, host, port, db);
}

/* The schema at PG_SCHEMA_VERSION, in one transaction, and the write of opened_at. */
static enum myo_status migrate(struct pg_store *s, struct myo_error *err)
{
    if (!begin(s, err))
        return MYO_E_INTERNAL;
    PGresult *res = query(s, "SELECT to_regclass('meta') IS NOT NULL", 0, NULL);
    if (res == NULL)
        return rollback(s, err, "cannot read the schema version");
    bool has_meta = strcmp(PQgetvalue(res, 0, 0), "t") == 0;
    PQclear(res);
    long version = 0;
    if (has_meta) {
        res = query(s, "SELECT value FROM meta WHERE key = 'schema_version'", 0, NULL);
        if (res == NULL)
            return rollback(s, err, "cannot read the schema version");
        char *end = NULL;
        if (PQntuples(res) == 1)
            version = strtol(PQgetvalue(res, 0, 0), &end, 10);
        bool readable = end != NULL && *end == '\0' && version > 0;
        PQclear(res);
        if (!readable) {
            run(s, "ROLLBACK", NULL);
            return myo_error_set(err, MYO_E_UNSUPPORTED, "",
                                 "job store %s has a table meta without a schema version: not "
                                 "a myoshare database? refusing to touch it",
                                 s->location);
        }
    }
    if (version > PG_SCHEMA_VERSION) {
        run(s, "ROLLBACK", NULL);
        return myo_error_set(err, MYO_E_UNSUPPORTED, "",
                             "job store %s has schema version %ld; this myoshared knows version "
                             "%d only (a newer daemon wrote it?): refusing to touch it",
                             s->location, version, PG_SCHEMA_VERSION);
    }
    for (long v = version; v < PG_SCHEMA_VERSION; v++) {
        res = PQexec(s->conn, migrations[v]); /* several statements, no parameters */
        bool ok = PQresultStatus(res) == PGRES_COMMAND_OK;
        PQclear(res);
        if (!ok)
            return rollback(s, err, "cannot create or migrate the schema");
    }
    struct params p = {.n = 0};
    p_int(&p, PG_SCHEMA_VERSION);
    p_int(&p, (long long)time(NULL));
    if (!run(s,
             "INSERT INTO meta (key, value) VALUES ('schema_version', $1), ('opened_at', $2) "
             "ON CONFLICT (key) DO UPDATE SET value = excluded.value",
             &p))
        return rollback(s, err, "cannot write");
    return commit(s, err);
}

enum myo_status myo_store_pg_open(const char *conninfo, void **b, const struct myo_store_ops **ops,
                                  struct myo_error *err)
{
    struct pg_store *s = calloc(1, sizeof *s);
    if (s == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    pthread_mutex_init(&s->lock, NULL);
    snprintf(s->location, sizeof s->location, "postgresql");
    /* dbname last: what the connection string says overrides the defaults before it */
    const char *const keys[] = {"connect_timeout", "fallback_application_name", "dbname", NULL};
    const char *const values[] = {CONNECT_TIMEOUT_S, "myoshared", conninfo, NULL};
    s->conn = PQconnectdbParams(keys, values, 1);
    if (s->conn != NULL)
        PQsetNoticeProcessor(s->conn, ignore_notice, NULL);
    if (s->conn == NULL || PQstatus(s->conn) != CONNECTION_OK) {
        if (s->conn != NULL && PQhost(s->conn) != NULL)
            set_location(s);
        pg_error(s, err, "cannot connect");
        pg_close(s);
        return MYO_E_INTERNAL;
    }
    set_location(s);
    session_setup(s->conn);
    enum myo_status st = migrate(s, err);
    if (st == MYO_OK) {
        /* the second connection, for LISTEN: the same parameters */
        s->listen = PQconnectdbParams(keys, values, 1);
        if (s->listen != NULL)
            PQsetNoticeProcessor(s->listen, ignore_notice, NULL);
        if (s->listen == NULL || PQstatus(s->listen) != CONNECTION_OK)
            st = myo_error_set(err, MYO_E_INTERNAL, "",
                               "job store %s: cannot open a second connection (for LISTEN)",
                               s->location);
    }
    if (st != MYO_OK) {
        pg_close(s);
        return st;
    }
    *b = s;
    *ops = &pg_ops;
    return MYO_OK;
}

static void pg_close(void *b)
{
    struct pg_store *s = b;
    if (s == NULL)
        return;
    PQfinish(s->conn);
    PQfinish(s->listen);
    pthread_mutex_destroy(&s->lock);
    free(s);
}

static const char *pg_location(const void *b)
{
    const struct pg_store *s = b;
    return s->location;
}

/* ---- writes ---- */

static enum myo_store_insert pg_insert(void *b, const struct myo_store_record *r,
                                       char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_store_insert out = MYO_STORE_FAILED;
    int n_ev = r->n_events < EVENTS_PER_INSERT ? r->n_events : EVENTS_PER_INSERT;
    struct stmt q;
    if (!stmt_init(&q, 8 + 3 * n_ev, 512 + (size_t)n_ev * EVENT_ROW_SQL)) {
        stmt_free(&q);
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
        return MYO_STORE_FAILED;
    }
    /* one statement: the job, its events and the NOTIFY (sent at the commit), all or nothing;
     * a key already taken inserts nothing (and waits for a transaction that holds it), and
     * then no row comes back */
    q_sql(&q, "WITH j AS (INSERT INTO jobs (id, owner, idem_key, request, status, created_at, "
              "time_limit_s, seq_reserved) VALUES (");
    q_text(&q, r->id, "");
    q_sql(&q, ",");
    q_text(&q, r->owner, "");
    q_sql(&q, ",");
    q_text(&q, r->idem_key, "");
    q_sql(&q, ",");
    q_param(&q, r->request, r->request_len, true, "");
    q_sql(&q, ",");
    q_text(&q, myo_job_status_str(r->status), "");
    q_sql(&q, ",");
    q_double(&q, r->created_at, "");
    q_sql(&q, ",");
    q_double(&q, r->time_limit_s, "");
    q_sql(&q, ",");
    q_int(&q, (long long)r->seq_reserved, "");
    q_sql(&q, ") ON CONFLICT (owner, idem_key) WHERE idem_key IS NOT NULL DO NOTHING "
              "RETURNING id)");
    if (n_ev > 0) {
        q_sql(&q, ", e AS (INSERT INTO events (job_id, seq, type, json) "
                  "SELECT j.id, v.seq, v.type, v.json FROM j, ");
        q_events(&q, r->events, n_ev);
        q_sql(&q, ")");
    }
    q_sql(&q, " SELECT pg_notify('" CHANNEL "', '') FROM j");
    bool more = r->n_events > n_ev; /* more events than one statement takes: a transaction */
    pthread_mutex_lock(&s->lock);
    PGresult *res = q_write(s, &q, more, "cannot insert the job", err);
    if (res == NULL)
        goto done;
    bool inserted = PQntuples(res) == 1;
    PQclear(res);
    if (!inserted) {
        const char *const kv[] = {r->owner, r->idem_key};
        res = query(s, "SELECT id, request FROM jobs WHERE owner = $1 AND idem_key = $2", 2, kv);
        if (res == NULL || PQntuples(res) != 1) {
            PQclear(res);
            if (more)
                rollback(s, err, "idempotency lookup");
            else
                pg_error(s, err, "idempotency lookup");
            goto done;
        }
        snprintf(existing, MYO_JOB_ID_LEN + 1, "%s", PQgetvalue(res, 0, 0));
        size_t n = (size_t)PQgetlength(res, 0, 1);
        out = n == r->request_len && memcmp(PQgetvalue(res, 0, 1), r->request, n) == 0
                  ? MYO_STORE_SAME
                  : MYO_STORE_CONFLICT;
        PQclear(res);
        if (more)
            run(s, "ROLLBACK", NULL);
        goto done;
    }
    if (more) {
        if (!insert_events(s, r->id, r->events + n_ev, r->n_events - n_ev)) {
            rollback(s, err, "cannot insert the job's events");
            goto done;
        }
        if (commit(s, err) != MYO_OK)
            goto done;
    }
    out = MYO_STORE_INSERTED;
done:
    pthread_mutex_unlock(&s->lock);
    stmt_free(&q);
    return out;
}

/* The job that holds the owner's key, compared with r's request (writes nothing). */
static enum myo_store_insert pg_find_key(void *b, const struct myo_store_record *r,
                                         char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_store_insert out = MYO_STORE_FAILED;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    const char *const kv[] = {r->owner, r->idem_key};
    myo_error_clear(err);
    PGresult *res = first_query(
        s, "SELECT id, request FROM jobs WHERE owner = $1 AND idem_key = $2", 2, kv, err);
    if (res == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "idempotency lookup");
        goto done;
    }
    if (PQntuples(res) == 1) {
        snprintf(existing, MYO_JOB_ID_LEN + 1, "%s", PQgetvalue(res, 0, 0));
        size_t n = (size_t)PQgetlength(res, 0, 1);
        out = n == r->request_len && memcmp(PQgetvalue(res, 0, 1), r->request, n) == 0
                  ? MYO_STORE_SAME
                  : MYO_STORE_CONFLICT;
    } else {
        out = MYO_STORE_ABSENT;
    }
    PQclear(res);
done:
    pthread_mutex_unlock(&s->lock);
    return out;
}

static enum myo_status update1(struct pg_store *s, const char *sql, const struct params *p,
                               struct myo_error *err, const char *what);

static enum myo_status pg_started(void *b, const char *id, double started_at, int attempts,
                                  uint64_t seq_reserved, const struct myo_store_event *event,
                                  struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    struct params p = {.n = 0};
    p_double(&p, started_at);
    p_int(&p, attempts);
    p_int(&p, (long long)seq_reserved);
    p_text(&p, id);
    if (event != NULL) {
        /* one statement, one round trip (the pool's thread waits for it before the next
         * dispatch); it may be sent twice after a reconnect: the same values again */
        char seq[24];
        snprintf(seq, sizeof seq, "%llu", (unsigned long long)event->seq);
        p_text(&p, seq);
        p_text(&p, myo_event_type_str(event->type));
        p_text(&p, event->json);
        return update1(s,
                       "WITH u AS (UPDATE jobs SET status = 'running', started_at = $1, "
                       "attempts = $2, seq_reserved = greatest(seq_reserved, $3) "
                       "WHERE id = $4 RETURNING id) "
                       "INSERT INTO events (job_id, seq, type, json) "
                       "SELECT id, $5, $6, $7 FROM u ON CONFLICT DO NOTHING",
                       &p, err, "cannot record the start");
    }
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err) || !begin(s, err))
        goto done;
    if (!run(s,
             "UPDATE jobs SET status = 'running', started_at = $1, attempts = $2, "
             "seq_reserved = greatest(seq_reserved, $3) WHERE id = $4",
             &p) ||
        !insert_events(s, id, event, event != NULL ? 1 : 0)) {
        rollback(s, err, "cannot record the start");
        goto done;
    }
    rc = commit(s, err);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* One statement on one job, in its own (implicit) transaction. */
static enum myo_status update1(struct pg_store *s, const char *sql, const struct params *p,
                               struct myo_error *err, const char *what)
{
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (connected(s, err)) {
        myo_error_clear(err);
        PGresult *res = first_query(s, sql, p->n, p->v, err);
        if (res != NULL)
            rc = MYO_OK;
        else if (err->message[0] == '\0')
            pg_error(s, err, what);
        PQclear(res);
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status pg_reserve(void *b, const char *id, uint64_t seq_reserved,
                                  struct myo_error *err)
{
    struct params p = {.n = 0};
    p_int(&p, (long long)seq_reserved);
    p_text(&p, id);
    return update1(b, "UPDATE jobs SET seq_reserved = greatest(seq_reserved, $1) WHERE id = $2", &p,
                   err, "cannot reserve event numbers");
}

static enum myo_status pg_requeue(void *b, const char *id, int attempts, struct myo_error *err)
{
    struct params p = {.n = 0};
    p_int(&p, attempts);
    p_text(&p, id);
    /* one statement with its NOTIFY, in one implicit transaction */
    return update1(b,
                   "WITH q AS (UPDATE jobs SET status = 'queued', attempts = $1, "
                   "lease_owner = NULL, lease_until = NULL "
                   "WHERE id = $2 AND finished_at IS NULL RETURNING id) "
                   "SELECT pg_notify('" CHANNEL "', '') FROM q",
                   &p, err, "cannot re-queue the job");
}

static enum myo_status pg_cancel(void *b, const char *id, struct myo_error *err)
{
    struct params p = {.n = 0};
    p_text(&p, id);
    return update1(b, "UPDATE jobs SET cancel_requested = true WHERE id = $1", &p, err,
                   "cannot record the cancel");
}

/* The final write; with an owner (not NULL), only while the job is running under its lease:
 * else nothing is written and *lost is set. One statement (the update, and the events that
 * fit in one: all of a small job's), or, with more events, a transaction. */
static enum myo_status finish(struct pg_store *s, const struct myo_store_record *r,
                              const char *owner, bool *lost, struct myo_error *err)
{
    enum myo_status rc = MYO_E_INTERNAL;
    if (lost != NULL)
        *lost = false;
    int n_ev = r->n_events < EVENTS_PER_INSERT ? r->n_events : EVENTS_PER_INSERT;
    struct stmt q;
    if (!stmt_init(&q, 11 + 3 * n_ev, 768 + (size_t)n_ev * EVENT_ROW_SQL)) {
        stmt_free(&q);
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    }
    q_sql(&q, "WITH u AS (UPDATE jobs SET status = ");
    q_text(&q, myo_job_status_str(r->status), "");
    q_sql(&q, ", reason = ");
    q_text(&q, myo_job_reason_str(r->reason), "");
    q_sql(&q, ", message = ");
    q_text(&q, r->message != NULL ? r->message : "", "");
    q_sql(&q, ", finished_at = ");
    q_double(&q, r->finished_at, "::float8");
    q_sql(&q, ", started_at = coalesce(");
    if (r->started_at > 0)
        q_double(&q, r->started_at, "::float8");
    else
        q_text(&q, NULL, "::float8");
    q_sql(&q, ", started_at), cancel_requested = ");
    q_text(&q, r->cancel_requested ? "true" : "false", "::boolean");
    q_sql(&q, ", iterations = ");
    q_int(&q, r->iterations, "::bigint");
    q_sql(&q, ", progress = ");
    q_param(&q, r->progress, r->progress_len, true, "::text");
    q_sql(&q, ", result = ");
    q_param(&q, r->result, r->result_len, true, "::text");
    q_sql(&q, ", lease_owner = NULL, lease_until = NULL WHERE id = ");
    q_text(&q, r->id, "");
    q_sql(&q, " AND (");
    q_text(&q, owner, "::text");
    q_sql(&q, " IS NULL OR (lease_owner = ");
    /* the same parameter again */
    char ph[16];
    snprintf(ph, sizeof ph, "$%d", q.n);
    q_sql(&q, ph);
    q_sql(&q, " AND status = 'running')) RETURNING id)");
    q_events_of_u(&q, r->events, n_ev);
    bool more = r->n_events > n_ev;
    pthread_mutex_lock(&s->lock);
    PGresult *res = q_write(s, &q, more, "cannot record the final state", err);
    if (res == NULL)
        goto done;
    bool ok = strcmp(PQgetvalue(res, 0, 0), "1") == 0;
    PQclear(res);
    if (!ok && owner != NULL) {
        /* the lease went to another daemon (or back to the queue): its run writes the end */
        if (more)
            run(s, "ROLLBACK", NULL);
        *lost = true;
        rc = MYO_OK;
        goto done;
    }
    if (!ok) {
        if (more)
            run(s, "ROLLBACK", NULL);
        rc = myo_error_set(err, MYO_E_INTERNAL, "",
                           "job store %s: cannot record the final state: no job %s", s->location,
                           r->id);
        goto done;
    }
    if (more) {
        if (!insert_events(s, r->id, r->events + n_ev, r->n_events - n_ev)) {
            rollback(s, err, "cannot record the events");
            goto done;
        }
        rc = commit(s, err);
    } else {
        rc = MYO_OK;
    }
done:
    pthread_mutex_unlock(&s->lock);
    stmt_free(&q);
    return rc;
}

static enum myo_status pg_finish(void *b, const struct myo_store_record *r, struct myo_error *err)
{
    return finish(b, r, NULL, NULL, err);
}

static enum myo_status pg_finish_leased(void *b, const struct myo_store_record *r,
                                        const char *owner, bool *lost, struct myo_error *err)
{
    return finish(b, r, owner, lost, err);
}

/* ---- reads ---- */

static char *dup_value(const PGresult *res, int row, int col, size_t *len)
{
    if (len != NULL)
        *len = 0;
    if (PQgetisnull(res, row, col))
        return NULL;
    size_t n = (size_t)PQgetlength(res, row, col);
    char *out = malloc(n + 1);
    if (out != NULL) {
        memcpy(out, PQgetvalue(res, row, col), n);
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

/* A record, without its events, from row of a JOB_COLUMNS result; NULL when out of memory
 * or corrupt. */
static struct myo_store_record *read_job(const PGresult *res, int row)
{
    struct myo_store_record *r = calloc(1, sizeof *r);
    if (r == NULL)
        return NULL;
    snprintf(r->id, sizeof r->id, "%s", PQgetvalue(res, row, 0));
    r->owner = dup_value(res, row, 1, NULL);
    r->idem_key = dup_value(res, row, 2, NULL);
    r->request = dup_value(res, row, 3, &r->request_len);
    int status = myo_store_parse_status(PQgetvalue(res, row, 4));
    r->reason = (enum myo_job_reason)myo_store_parse_reason(PQgetvalue(res, row, 5));
    r->message = dup_value(res, row, 6, NULL);
    r->attempts = atoi(PQgetvalue(res, row, 7));
    r->created_at = strtod(PQgetvalue(res, row, 8), NULL);
    r->started_at = strtod(PQgetvalue(res, row, 9), NULL);
    r->finished_at = strtod(PQgetvalue(res, row, 10), NULL);
    r->time_limit_s = strtod(PQgetvalue(res, row, 11), NULL);
    r->cancel_requested = strcmp(PQgetvalue(res, row, 12), "t") == 0;
    r->iterations = strtol(PQgetvalue(res, row, 13), NULL, 10);
    r->progress = dup_value(res, row, 14, &r->progress_len);
    r->result = dup_value(res, row, 15, &r->result_len);
    r->seq_reserved = strtoull(PQgetvalue(res, row, 16), NULL, 10);
    if (status < 0 || r->owner == NULL || r->request == NULL || r->message == NULL) {
        myo_store_record_free(r);
        return NULL;
    }
    r->status = (enum myo_job_status)status;
    return r;
}

/* The events of r from the rows of es whose columns col, col + 1, col + 2 are seq, type and
 * json (in order; rows with a NULL seq are skipped: a job without events, left-joined). */
static bool read_events(struct myo_store_record *r, const PGresult *es, int col)
{
    int rows = PQntuples(es);
    struct myo_store_event *ev = rows > 0 ? calloc((size_t)rows, sizeof *ev) : NULL;
    bool ok = rows == 0 || ev != NULL;
    r->events = ev;
    for (int i = 0; ok && i < rows; i++) {
        if (PQgetisnull(es, i, col))
            continue;
        int type = myo_store_parse_event(PQgetvalue(es, i, col + 1));
        if (type < 0)
            continue;
        struct myo_store_event *e = &ev[r->n_events];
        e->seq = strtoull(PQgetvalue(es, i, col), NULL, 10);
        e->type = (enum myo_event_type)type;
        e->json = dup_value(es, i, col + 2, &e->len);
        if (e->json == NULL)
            ok = false;
        else
            r->n_events++;
    }
    return ok;
}

/* A record from row of a JOB_COLUMNS result and its events; NULL when out of memory, corrupt
 * or the events cannot be read. */
static struct myo_store_record *read_record(struct pg_store *s, const PGresult *res, int row)
{
    struct myo_store_record *r = read_job(res, row);
    if (r == NULL)
        return NULL;
    const char *const idv[] = {r->id};
    PGresult *es =
        query(s, "SELECT seq, type, json FROM events WHERE job_id = $1 ORDER BY seq", 1, idv);
    bool ok = es != NULL && read_events(r, es, 0);
    PQclear(es);
    if (!ok) {
        myo_store_record_free(r);
        return NULL;
    }
    return r;
}

static enum myo_status pg_load_pending(void *b,
                                       void (*fn)(void *user, const struct myo_store_record *rec),
                                       void *user, struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    myo_error_clear(err);
    PGresult *res = first_query(
        s, "SELECT " JOB_COLUMNS " FROM jobs WHERE finished_at IS NULL ORDER BY seq", 0, NULL, err);
    if (res == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "cannot read the pending jobs");
        goto done;
    }
    rc = MYO_OK;
    for (int i = 0; i < PQntuples(res); i++) {
        struct myo_store_record *r = read_record(s, res, i);
        if (r == NULL) {
            rc = pg_error(s, err, "cannot read a pending job");
            break;
        }
        fn(user, r);
        myo_store_record_free(r);
    }
    PQclear(res);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status pg_get(void *b, const char *id, const char *owner,
                              struct myo_store_record **out, struct myo_error *err)
{
    struct pg_store *s = b;
    *out = NULL;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    const char *const idv[] = {id, owner};
    myo_error_clear(err);
    /* with an owner, another owner's job is not even read: it costs what a missing one does.
     * One statement (one round trip, one snapshot): the job's row, then its events, as rows
     * of JOB_COLUMNS and seq, type, json (each row NULL in the other part) */
    PGresult *res = first_query(
        s,
        "SELECT " JOB_COLUMNS ", NULL AS eseq, NULL AS etype, NULL AS ejson, 0 AS part FROM jobs "
        "WHERE id = $1 AND ($2::text IS NULL OR owner = $2) UNION ALL SELECT NULL, NULL, NULL, "
        "NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, "
        "seq, type, json, 1 FROM events WHERE job_id = $1 AND EXISTS (SELECT 1 FROM jobs "
        "WHERE id = $1 AND ($2::text IS NULL OR owner = $2)) ORDER BY part, eseq",
        2, idv, err);
    if (res == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "cannot read a job");
        goto done;
    }
    rc = MYO_OK;
    if (PQntuples(res) > 0) {
        *out = read_job(res, 0);
        if (*out != NULL && !read_events(*out, res, 17)) {
            myo_store_record_free(*out);
            *out = NULL;
        }
        if (*out == NULL)
            rc = pg_error(s, err, "cannot read a job");
    }
    PQclear(res);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* The owner's jobs, newest first (GET /v1/jobs). */
static enum myo_status pg_list_owned(void *b, const char *owner, long max,
                                     void (*fn)(void *user, const struct myo_store_summary *sum),
                                     void *user, struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    struct params p = {.n = 0};
    p_text(&p, owner);
    p_int(&p, max);
    myo_error_clear(err);
    PGresult *res = first_query(s,
                                "SELECT id, status, created_at, coalesce(started_at, 0), "
                                "coalesce(finished_at, 0) FROM jobs WHERE owner = $1 "
                                "ORDER BY seq DESC LIMIT $2",
                                p.n, p.v, err);
    if (res == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "cannot list the jobs");
        goto done;
    }
    rc = MYO_OK;
    for (int i = 0; i < PQntuples(res); i++) {
        struct myo_store_summary sum;
        const char *id = PQgetvalue(res, i, 0);
        int code = myo_store_parse_status(PQgetvalue(res, i, 1));
        if (strlen(id) != MYO_JOB_ID_LEN || code < 0)
            continue; /* a row of no job this daemon knows: not listed */
        memcpy(sum.id, id, MYO_JOB_ID_LEN + 1);
        sum.status = (enum myo_job_status)code;
        sum.created_at = strtod(PQgetvalue(res, i, 2), NULL);
        sum.started_at = strtod(PQgetvalue(res, i, 3), NULL);
        sum.finished_at = strtod(PQgetvalue(res, i, 4), NULL);
        fn(user, &sum);
    }
    PQclear(res);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status pg_prune(void *b, double now, double max_age_s, long max_finished,
                                void (*fn)(void *user, const char *id), void *user, long *deleted,
                                struct myo_error *err)
{
    struct pg_store *s = b;
    *deleted = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    PGresult *res = NULL;
    pthread_mutex_lock(&s->lock);
    if (connected(s, err)) {
        struct params p = {.n = 0};
        p_double(&p, now - max_age_s);
        p_int(&p, max_finished);
        /* one statement: deleted all together or not at all */
        res = query(s,
                    "DELETE FROM jobs WHERE finished_at IS NOT NULL AND (finished_at < $1 OR "
                    "seq NOT IN (SELECT seq FROM jobs WHERE finished_at IS NOT NULL "
                    "ORDER BY finished_at DESC, seq DESC LIMIT $2)) RETURNING id",
                    p.n, p.v);
        rc = res != NULL ? MYO_OK : pg_error(s, err, "cannot prune");
    }
    pthread_mutex_unlock(&s->lock);
    if (rc == MYO_OK) {
        *deleted = PQntuples(res);
        for (int i = 0; fn != NULL && i < PQntuples(res); i++)
            fn(user, PQgetvalue(res, i, 0));
    }
    PQclear(res);
    return rc;
}

static enum myo_status pg_rewrite_requests(void *b,
                                           char *(*fn)(void *user, const char *request, size_t len),
                                           void *user, long *rewritten, struct myo_error *err)
{
    struct pg_store *s = b;
    *rewritten = 0;
    long n = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err) || !begin(s, err))
        goto done;
    PGresult *sel = query(s, "SELECT id, request FROM jobs WHERE idem_key IS NOT NULL", 0, NULL);
    if (sel == NULL) {
        rollback(s, err, "cannot read the stored requests");
        goto done;
    }
    bool ok = true;
    for (int i = 0; ok && i < PQntuples(sel); i++) {
        const char *req = PQgetvalue(sel, i, 1);
        size_t len = (size_t)PQgetlength(sel, i, 1);
        char *now = fn(user, req, len);
        if (now != NULL && (strlen(now) != len || memcmp(now, req, len) != 0)) {
            const char *const v[] = {now, PQgetvalue(sel, i, 0)};
            PGresult *up = query(s, "UPDATE jobs SET request = $1 WHERE id = $2", 2, v);
            ok = up != NULL;
            PQclear(up);
            n++;
        }
        free(now);
    }
    PQclear(sel);
    if (!ok) {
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

/* ---- the shared queue ---- */

/* The columns of a claimed job (those of JOB_COLUMNS, named), with its started_at as it was
 * before the claim (pick.s0); then its events, one row each (left-joined: one row of NULLs
 * when it has none). */
#define CLAIMED                                                                                    \
    "SELECT c.*, e.seq, e.type, e.json FROM c LEFT JOIN events e ON e.job_id = c.id "              \
    "ORDER BY e.seq"
#define CLAIM_RETURNING(started)                                                                   \
    " RETURNING jobs.id, jobs.owner, jobs.idem_key, jobs.request, jobs.status, jobs.reason, "      \
    "jobs.message, jobs.attempts, jobs.created_at, " started " AS started_at, "                    \
    "coalesce(jobs.finished_at, 0) AS finished_at, jobs.time_limit_s, jobs.cancel_requested, "     \
    "jobs.iterations, jobs.progress, jobs.result, jobs.seq_reserved) "

static enum myo_status pg_claim(void *b, const char *owner, double lease_s, const char *id,
                                double started_at, struct myo_store_record **out,
                                struct myo_error *err)
{
    struct pg_store *s = b;
    *out = NULL;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    struct params p = {.n = 0};
    p_text(&p, owner);
    p_double(&p, lease_s);
    if (id != NULL)
        p_text(&p, id);
    else
        p_time(&p, started_at);
    myo_error_clear(err);
    /* the oldest queued row nobody else has locked: two claimers never get the same one and
     * never wait for each other. A run counts as an attempt, and is the start (started_at);
     * a claim of one job by its id (to end it: a cancel while queued) is neither. One
     * statement each, with the job's events: one round trip, committed before it returns. */
    PGresult *res =
        id == NULL
            ? first_query(s,
                          "WITH pick AS (SELECT seq, coalesce(started_at, 0) AS s0 FROM jobs "
                          "WHERE status = 'queued' ORDER BY seq FOR UPDATE SKIP LOCKED LIMIT 1), "
                          "c AS (UPDATE jobs SET status = 'running', lease_owner = $1, "
                          "lease_until = " NOW " + $2, attempts = attempts + 1, "
                          "started_at = coalesce($3::float8, jobs.started_at) "
                          "FROM pick WHERE jobs.seq = pick.seq" CLAIM_RETURNING("pick.s0") CLAIMED,
                          p.n, p.v, err)
            : first_query(s,
                          "WITH c AS (UPDATE jobs SET status = 'running', lease_owner = $1, "
                          "lease_until = " NOW
                          " + $2 WHERE id = $3 AND status = 'queued'" CLAIM_RETURNING(
                              "coalesce(jobs.started_at, 0)") CLAIMED,
                          p.n, p.v, err);
    if (res == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "cannot claim a job");
        goto done;
    }
    rc = MYO_OK;
    if (PQntuples(res) > 0) {
        *out = read_job(res, 0);
        if (*out != NULL && !read_events(*out, res, 17)) {
            myo_store_record_free(*out);
            *out = NULL;
        }
        if (*out == NULL)
            rc = pg_error(s, err, "cannot read a claimed job");
    }
    PQclear(res);
done:
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status pg_renew(void *b, const char *owner, double lease_s,
                                void (*fn)(void *user, const char *id, bool cancel_requested),
                                void *user, struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    PGresult *res = NULL;
    pthread_mutex_lock(&s->lock);
    if (connected(s, err)) {
        struct params p = {.n = 0};
        p_text(&p, owner);
        p_double(&p, lease_s);
        myo_error_clear(err);
        res = first_query(s,
                          "UPDATE jobs SET lease_until = " NOW " + $2 "
                          "WHERE lease_owner = $1 AND status = 'running' "
                          "RETURNING id, cancel_requested",
                          p.n, p.v, err);
        if (res != NULL)
            rc = MYO_OK;
        else if (err->message[0] == '\0')
            pg_error(s, err, "cannot renew the leases");
    }
    pthread_mutex_unlock(&s->lock);
    for (int i = 0; rc == MYO_OK && i < PQntuples(res); i++)
        fn(user, PQgetvalue(res, i, 0), strcmp(PQgetvalue(res, i, 1), "t") == 0);
    PQclear(res);
    return rc;
}

static enum myo_status pg_expire(void *b, const char *owner, double lease_s, int max_attempts,
                                 void (*fn)(void *user, const struct myo_store_record *rec),
                                 void *user, long *requeued, struct myo_error *err)
{
    struct pg_store *s = b;
    *requeued = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    PGresult *taken = NULL;
    pthread_mutex_lock(&s->lock);
    if (!connected(s, err))
        goto done;
    /* every daemon asks every second, and almost always nothing expired: one statement says
     * so, without the transaction of two updates */
    myo_error_clear(err);
    PGresult *any = first_query(s,
                                "SELECT 1 FROM jobs WHERE status = 'running' AND "
                                "coalesce(lease_until, 0) < " NOW " LIMIT 1",
                                0, NULL, err);
    if (any == NULL) {
        if (err->message[0] == '\0')
            pg_error(s, err, "cannot look for expired leases");
        goto done;
    }
    bool none = PQntuples(any) == 0;
    PQclear(any);
    if (none) {
        rc = MYO_OK;
        goto done;
    }
    if (!begin(s, err))
        goto done;
    struct params p = {.n = 0};
    p_int(&p, max_attempts);
    PGresult *res = query(s,
                          "UPDATE jobs SET status = 'queued', lease_owner = NULL, "
                          "lease_until = NULL WHERE status = 'running' AND "
                          "coalesce(lease_until, 0) < " NOW " AND attempts < $1 AND "
                          "NOT cancel_requested RETURNING id",
                          p.n, p.v);
    if (res == NULL) {
        rollback(s, err, "cannot re-queue the jobs of expired leases");
        goto done;
    }
    long n = PQntuples(res);
    PQclear(res);
    if (n > 0 && !run(s, "NOTIFY " CHANNEL, NULL)) {
        rollback(s, err, "cannot notify");
        goto done;
    }
    /* the others may not run again (attempts exhausted, or a cancel pending): leased to the
     * caller, which ends them */
    struct params q = {.n = 0};
    p_text(&q, owner);
    p_double(&q, lease_s);
    taken = query(s,
                  "UPDATE jobs SET lease_owner = $1, lease_until = " NOW " + $2 "
                  "WHERE status = 'running' AND coalesce(lease_until, 0) < " NOW
                  " RETURNING " JOB_COLUMNS,
                  q.n, q.v);
    if (taken == NULL) {
        rollback(s, err, "cannot take over the jobs of expired leases");
        goto done;
    }
    struct myo_store_record **recs =
        PQntuples(taken) > 0 ? calloc((size_t)PQntuples(taken), sizeof *recs) : NULL;
    bool ok = PQntuples(taken) == 0 || recs != NULL;
    for (int i = 0; ok && i < PQntuples(taken); i++)
        ok = (recs[i] = read_record(s, taken, i)) != NULL;
    if (!ok || commit(s, err) != MYO_OK) {
        if (!ok)
            rollback(s, err, "cannot read the jobs of expired leases");
        for (int i = 0; recs != NULL && i < PQntuples(taken); i++)
            myo_store_record_free(recs[i]);
        free(recs);
        goto done;
    }
    rc = MYO_OK;
    *requeued = n;
    pthread_mutex_unlock(&s->lock);
    /* fn runs without the store's lock: it may call the store */
    for (int i = 0; i < PQntuples(taken); i++) {
        fn(user, recs[i]);
        myo_store_record_free(recs[i]);
    }
    free(recs);
    PQclear(taken);
    return rc;
done:
    PQclear(taken);
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static enum myo_status pg_progress(void *b, const char *owner, const struct myo_store_record *r,
                                   bool *lost, struct myo_error *err)
{
    struct pg_store *s = b;
    enum myo_status rc = MYO_E_INTERNAL;
    *lost = false;
    int n_ev = r->n_events < EVENTS_PER_INSERT ? r->n_events : EVENTS_PER_INSERT;
    struct stmt q;
    if (!stmt_init(&q, 4 + 3 * n_ev, 512 + (size_t)n_ev * EVENT_ROW_SQL)) {
        stmt_free(&q);
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    }
    /* one statement (as the final write: finish) when the events fit in one */
    q_sql(&q, "WITH u AS (UPDATE jobs SET iterations = ");
    q_int(&q, r->iterations, "::bigint");
    q_sql(&q, ", progress = ");
    q_param(&q, r->progress, r->progress_len, true, "::text");
    q_sql(&q, " WHERE id = ");
    q_text(&q, r->id, "");
    q_sql(&q, " AND lease_owner = ");
    q_text(&q, owner, "");
    q_sql(&q, " AND status = 'running' RETURNING id)");
    q_events_of_u(&q, r->events, n_ev);
    bool more = r->n_events > n_ev;
    pthread_mutex_lock(&s->lock);
    PGresult *res = q_write(s, &q, more, "cannot record the progress", err);
    if (res == NULL)
        goto done;
    bool held = strcmp(PQgetvalue(res, 0, 0), "1") == 0;
    PQclear(res);
    if (!held) {
        if (more)
            run(s, "ROLLBACK", NULL);
        *lost = true;
        rc = MYO_OK;
        goto done;
    }
    if (more) {
        if (!insert_events(s, r->id, r->events + n_ev, r->n_events - n_ev)) {
            rollback(s, err, "cannot record the events");
            goto done;
        }
        rc = commit(s, err);
    } else {
        rc = MYO_OK;
    }
done:
    pthread_mutex_unlock(&s->lock);
    stmt_free(&q);
    return rc;
}

static enum myo_status pg_count_queued(void *b, long *n, struct myo_error *err)
{
    struct pg_store *s = b;
    *n = 0;
    enum myo_status rc = MYO_E_INTERNAL;
    pthread_mutex_lock(&s->lock);
    if (connected(s, err)) {
        myo_error_clear(err);
        PGresult *res =
            first_query(s, "SELECT count(*) FROM jobs WHERE status = 'queued'", 0, NULL, err);
        if (res != NULL) {
            *n = strtol(PQgetvalue(res, 0, 0), NULL, 10);
            rc = MYO_OK;
        } else if (err->message[0] == '\0') {
            pg_error(s, err, "cannot count the queued jobs");
        }
        PQclear(res);
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

/* Waits on the LISTEN connection (its own: the store's mutex is not taken). */
static int pg_wait(void *b, double timeout_s, struct myo_error *err)
{
    struct pg_store *s = b;
    if (PQstatus(s->listen) != CONNECTION_OK || !s->listening) {
        /* the connection may look fine and be gone (the server restarted): a failed LISTEN
         * is tried once more on a new one */
        for (int i = 0; i < 2 && !s->listening; i++) {
            if (i > 0 || PQstatus(s->listen) != CONNECTION_OK)
                PQreset(s->listen);
            PGresult *res =
                PQstatus(s->listen) == CONNECTION_OK ? PQexec(s->listen, "LISTEN " CHANNEL) : NULL;
            s->listening = PQresultStatus(res) == PGRES_COMMAND_OK;
            PQclear(res);
        }
        if (!s->listening) {
            myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: cannot LISTEN", s->location);
            return -1;
        }
        return 1; /* notifications may have been missed meanwhile: look */
    }
    int fd = PQsocket(s->listen);
    struct pollfd pfd = {fd, POLLIN, 0};
    int r = poll(&pfd, 1, (int)(timeout_s * 1e3));
    if (r < 0 && errno != EINTR) {
        myo_error_set(err, MYO_E_INTERNAL, "", "poll: %s", strerror(errno));
        return -1;
    }
    if (r <= 0)
        return 0;
    if (!PQconsumeInput(s->listen)) {
        s->listening = false;
        myo_error_set(err, MYO_E_INTERNAL, "", "job store %s: the LISTEN connection was lost",
                      s->location);
        return -1;
    }
    int got = 0;
    PGnotify *n;
    while ((n = PQnotifies(s->listen)) != NULL) {
        got = 1;
        PQfreemem(n);
    }
    return got;
}

static const struct myo_store_ops pg_ops = {
    .close = pg_close,
    .location = pg_location,
    .insert = pg_insert,
    .find_key = pg_find_key,
    .started = pg_started,
    .reserve = pg_reserve,
    .requeue = pg_requeue,
    .cancel = pg_cancel,
    .finish = pg_finish,
    .finish_leased = pg_finish_leased,
    .claim = pg_claim,
    .renew = pg_renew,
    .expire = pg_expire,
    .count_queued = pg_count_queued,
    .progress = pg_progress,
    .wait = pg_wait,
    .load_pending = pg_load_pending,
    .get = pg_get,
    .list_owned = pg_list_owned,
    .prune = pg_prune,
    .rewrite_requests = pg_rewrite_requests,
};
