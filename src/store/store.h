/* src/store/store.h — the durable job store: one small interface, one backend per file.
 *
 * DESIGN: the job table (jobs.c) stays the fast path: live state, the queue, the event log
 * that streams wait on, all in memory under one lock. The store is the source of truth on
 * restart and for finished jobs that the table no longer caches. jobs.c is its only caller
 * and calls it outside the table lock, at the moments that matter:
 *   insert    a new job with its queued event, in one transaction; POST /v1/jobs answers 202
 *             only after this commit (the job enters the in-memory queue after it). The
 *             idempotency key is a unique index on (owner, key), so a second insert with the
 *             same key is refused by the store itself, whichever daemon thread tries;
 *   started   status running, attempts + 1, the started event, and a reservation of event
 *             sequence numbers (seq_reserved; re-reserved every MYO_STORE_SEQ_BLOCK events),
 *             so that after a crash the job's next events get numbers above any a client may
 *             have seen, even though iteration events are not written one by one (in a
 *             shared store the claim of a job's first start is its start: claim);
 *   requeue   a running job back to queued (its worker died: bounded attempts; or the
 *             daemon stopped gracefully before it finished: that run does not count);
 *   cancel    cancel_requested of a running job (a restart then does not run it again);
 *   finish    the final state, the error, the result unless the final event holds it (jobs.c
 *             passes NULL then, and reads it back from that event), and the whole (thinned)
 *             event log: the iteration events are written here, once, in the transaction of
 *             the final event.
 * A crash therefore loses at most the iteration events of the jobs in flight, never an
 * accepted job nor a final result that was committed. Reads: the pending jobs (queued and
 * running, in submission order) at start, one job by id (a finished job the table evicted),
 * and the pruning of finished jobs by age and count (retention). At start the daemon also
 * brings the stored requests of keyed jobs to today's canonical form (rewrite_requests).
 * Everything here is backend-neutral, and store.c forwards each call to the backend that
 * myo_store_open() chose (store_backend.h): store_sqlite.c (the only file that includes
 * sqlite3.h) implements it on an embedded SQLite database in WAL mode with synchronous=FULL,
 * the default, for one daemon per data directory; store_pg.c (the only file that includes
 * libpq-fe.h) on a PostgreSQL database named by a connection string, which several daemons
 * share (issue 21): there the store is also the queue (myo_store_shared()). A daemon claims a
 * queued job (claim: `FOR UPDATE SKIP LOCKED`, so exactly one daemon gets it) under a lease it
 * renews (renew, which also returns the cancel flags that other daemons set); a daemon that
 * stops renewing loses its jobs to the others' expire (queued again, attempts counted, or
 * ended past max_attempts); its late final write is refused (finish_leased checks the lease),
 * so one run alone writes a job's end. insert and requeue NOTIFY the others (wait). jobs.c
 * keeps in memory only the jobs its daemon runs, and reads the others' here; so that they
 * can be shown and streamed elsewhere, the running daemon writes their progress and new
 * iteration events every second (progress), under the same lease check.
 * Every function is thread-safe (each backend serializes on one connection and one mutex: a
 * commit is a few milliseconds). On a failure a function returns a negative myo_status and
 * fills err with words for the log; the PostgreSQL backend reconnects at the next call after
 * a lost connection.
 */
#ifndef MYO_STORE_STORE_H
#define MYO_STORE_STORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "job.h"
#include "myoshare/status.h"

#define MYO_STORE_SCHEMA_VERSION 1    /* SQLite's (PRAGMA user_version) */
#define MYO_STORE_PG_SCHEMA_VERSION 2 /* PostgreSQL's (meta.schema_version): 2 added leases */
#define MYO_STORE_SEQ_BLOCK 1024      /* event sequence numbers reserved at a time */

struct myo_store_config {
    const char *dir; /* SQLite: the data directory; created (mode 0700) when missing */
    /* NULL or "": SQLite in dir. Else a PostgreSQL connection string, a URI
     * (postgresql://[user@][host][:port][/dbname][?param=value...], or postgres://) or
     * libpq's keyword=value form; what it leaves out comes from the PG* environment
     * variables, so "postgresql://" alone is all of them. dir is then not used. */
    const char *url;
};

struct myo_store_event {
    uint64_t seq;
    enum myo_event_type type;
    const char *json;
    size_t len;
};

/** One job as written or read. Strings without a length are NUL-terminated. A text with a
 *  length (request, progress, result, an event's json) is written by that length: a record
 *  given to the store need not end it with a NUL (the daemon's result is a slice of its final
 *  event's text), except an event's json, which does. A record read from the store has every
 *  text NUL-terminated, lengths excluding the NUL; there (myo_store_get,
 *  myo_store_load_pending) the store owns the strings and events: release with
 *  myo_store_record_free(). */
struct myo_store_record {
    char id[MYO_JOB_ID_LEN + 1];
    const char *owner;    /* "" without access control */
    const char *idem_key; /* NULL: none */
    const char *request;  /* canonical request JSON */
    size_t request_len;
    enum myo_job_status status;
    enum myo_job_reason reason;
    const char *message;                                      /* "" unless failed */
    int attempts;                                             /* times started */
    double created_at, started_at, finished_at, time_limit_s; /* 0: not yet */
    bool cancel_requested;
    long iterations;
    const char *progress; /* latest progress object or NULL */
    size_t progress_len;
    const char *result; /* result JSON or NULL */
    size_t result_len;
    uint64_t seq_reserved; /* event sequence numbers up to this may have been handed out */
    const struct myo_store_event *events;
    int n_events;
};

struct myo_store;

/** Whether url names a PostgreSQL store (a postgresql:// or postgres:// URI, or keyword=value). */
bool myo_store_url_is_pg(const char *url);

/** Opens (creating when needed) the store in cfg->dir, or the PostgreSQL database of
 *  cfg->url (its schema created or migrated), and checks it can write there: a missing
 *  permission, a read-only or full file system, a server that cannot be reached, or an
 *  unknown (newer) schema version is an error with the reason and the place in
 *  err->message (never a password). */
enum myo_status myo_store_open(const struct myo_store_config *cfg, struct myo_store **out,
                               struct myo_error *err);
void myo_store_close(struct myo_store *store); /* NULL is fine */
/** Where the data lives (for the log): the SQLite file, or postgresql://user@host:port/dbname
 *  without the password. */
const char *myo_store_location(const struct myo_store *store);

enum myo_store_insert {
    MYO_STORE_INSERTED = 0,
    MYO_STORE_SAME,     /* the owner's key is taken by a job with the same request: *existing */
    MYO_STORE_CONFLICT, /* the owner's key is taken by a job with another request: *existing */
    MYO_STORE_FAILED,   /* nothing written: err says why */
    MYO_STORE_ABSENT,   /* myo_store_find_key: no job of the owner holds the key */
};
/** Inserts a queued job and its events (the queued event). existing receives the id of the
 *  job that holds the key, for SAME and CONFLICT. */
enum myo_store_insert myo_store_insert(struct myo_store *store, const struct myo_store_record *rec,
                                       char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err);

enum myo_status myo_store_started(struct myo_store *store, const char *id, double started_at,
                                  int attempts, uint64_t seq_reserved,
                                  const struct myo_store_event *event, struct myo_error *err);
enum myo_status myo_store_reserve(struct myo_store *store, const char *id, uint64_t seq_reserved,
                                  struct myo_error *err);
/** Back to queued, with attempts (the starts that count against the bound). */
enum myo_status myo_store_requeue(struct myo_store *store, const char *id, int attempts,
                                  struct myo_error *err);
enum myo_status myo_store_cancel(struct myo_store *store, const char *id, struct myo_error *err);
/** Writes the final state of rec (status, reason, message, finished_at, iterations,
 *  progress, result) and all of rec's events (those already there are kept). */
enum myo_status myo_store_finish(struct myo_store *store, const struct myo_store_record *rec,
                                 struct myo_error *err);

/* ---- the shared queue: several daemons on one database (PostgreSQL; issue 21) ----
 * A backend for one daemon (SQLite) has none of these: they return MYO_E_UNSUPPORTED (wait:
 * -1), and myo_store_shared() says false. Leases are in seconds of the server's clock. */

/** Whether the store is a queue that several daemons share. */
bool myo_store_shared(const struct myo_store *store);
/** Claims a queued job for owner (a daemon's id) under a lease of lease_s seconds: the oldest
 *  (id NULL: status running, attempts + 1, and started_at when > 0: the claim is the start,
 *  its started event written later, by progress or the final write; two claimers never get
 *  the same job), or the job id if it is queued (status running, attempts and started_at
 *  unchanged: to end it). *out is the claimed record (the store's: myo_store_record_free()),
 *  with its events and the started_at it had before the claim (0: never started), NULL when
 *  there was none. */
enum myo_status myo_store_claim(struct myo_store *store, const char *owner, double lease_s,
                                const char *id, double started_at, struct myo_store_record **out,
                                struct myo_error *err);
/** Extends owner's leases of its running jobs by lease_s from now; fn(user, id, cancel) for
 *  each job still leased by owner, with its cancel_requested flag (a job of owner's that is
 *  not named lost its lease). */
enum myo_status myo_store_renew(struct myo_store *store, const char *owner, double lease_s,
                                void (*fn)(void *user, const char *id, bool cancel_requested),
                                void *user, struct myo_error *err);
/** The running jobs whose lease ran out: queued again (*requeued counts them) while they have
 *  had fewer than max_attempts starts and no cancel is pending; the others are leased to
 *  owner and passed to fn (called without the store's lock), for owner to end them. */
enum myo_status myo_store_expire(struct myo_store *store, const char *owner, double lease_s,
                                 int max_attempts,
                                 void (*fn)(void *user, const struct myo_store_record *rec),
                                 void *user, long *requeued, struct myo_error *err);
/** myo_store_finish(), but only while the job runs under owner's lease; otherwise nothing is
 *  written, *lost is set and MYO_OK returned (another run writes the end). */
enum myo_status myo_store_finish_leased(struct myo_store *store, const struct myo_store_record *rec,
                                        const char *owner, bool *lost, struct myo_error *err);
/** A running job's progress while owner holds its lease: rec's iterations and progress, and
 *  rec's events (new ones: those already there are kept), so that the other daemons can
 *  show and stream them; otherwise nothing is written and *lost is set. */
enum myo_status myo_store_progress(struct myo_store *store, const char *owner,
                                   const struct myo_store_record *rec, bool *lost,
                                   struct myo_error *err);
/** The number of queued jobs (of every daemon). */
enum myo_status myo_store_count_queued(struct myo_store *store, long *n, struct myo_error *err);
/** Waits up to timeout_s for a change to the queue (a job inserted or queued again, by any
 *  daemon): 1 when there was one (or may have been), 0 when the time ran out, -1 on an error
 *  (err says which; the next call reconnects). One thread at a time. */
int myo_store_wait(struct myo_store *store, double timeout_s, struct myo_error *err);

/** Calls fn for every queued or running job, in submission order, with a record valid during
 *  the call. */
enum myo_status myo_store_load_pending(struct myo_store *store,
                                       void (*fn)(void *user, const struct myo_store_record *rec),
                                       void *user, struct myo_error *err);
/** The job that holds rec's idempotency key for rec's owner, compared with rec's request:
 *  SAME or CONFLICT (existing gets its id), ABSENT, or FAILED. Writes nothing. */
enum myo_store_insert myo_store_find_key(struct myo_store *store,
                                         const struct myo_store_record *rec,
                                         char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err);
/** The job with this id, with its events: *out is a new record or NULL when there is none. */
enum myo_status myo_store_get(struct myo_store *store, const char *id,
                              struct myo_store_record **out, struct myo_error *err);
/** The same, but only a job of this owner: another owner's is not read, *out is NULL. */
enum myo_status myo_store_get_owned(struct myo_store *store, const char *id, const char *owner,
                                    struct myo_store_record **out, struct myo_error *err);
void myo_store_record_free(struct myo_store_record *rec);

/** One job of a listing: what GET /v1/jobs shows of it (issue #20). */
struct myo_store_summary {
    char id[MYO_JOB_ID_LEN + 1];
    enum myo_job_status status;
    double created_at, started_at, finished_at; /* 0: not yet */
};
/** The owner's jobs, newest first, at most max: fn(user, summary) for each, with a summary
 *  valid during the call. Another owner's jobs are not read. */
enum myo_status myo_store_list_owned(struct myo_store *store, const char *owner, long max,
                                     void (*fn)(void *user, const struct myo_store_summary *s),
                                     void *user, struct myo_error *err);

/** Deletes finished jobs that finished before now - max_age_s, and the oldest finished jobs
 *  beyond max_finished; fn(user, id) is called for each deleted job. *deleted counts them. */
enum myo_status myo_store_prune(struct myo_store *store, double now, double max_age_s,
                                long max_finished, void (*fn)(void *user, const char *id),
                                void *user, long *deleted, struct myo_error *err);

/** Passes the stored request of every job with an idempotency key through fn, which returns
 *  the request's canonical text today (malloc'd; NULL leaves it as it is), and stores what
 *  changed, in one transaction. An idempotent retry compares its canonical request with the
 *  stored one byte for byte; after an upgrade that added a request field with a default, the
 *  requests stored before it lack that field: the daemon calls this at start so that such a
 *  retry still finds its job. *rewritten counts the requests changed. */
enum myo_status myo_store_rewrite_requests(struct myo_store *store,
                                           char *(*fn)(void *user, const char *request, size_t len),
                                           void *user, long *rewritten, struct myo_error *err);

#endif
