/* src/store/store_backend.h — what a backend of store.h provides (internal to src/store/).
 *
 * store.c holds the public functions of store.h and forwards each to the backend that
 * myo_store_open() chose: store_sqlite.c (a data directory, the default) or store_pg.c (a
 * PostgreSQL connection string). A backend's handle is its own struct, passed back as the
 * void * b. The records a backend reads are built with malloc'd strings and events, so that
 * one myo_store_record_free() (store.c) releases those of either backend.
 */
#ifndef MYO_STORE_STORE_BACKEND_H
#define MYO_STORE_STORE_BACKEND_H

#include "store.h"

struct myo_store_ops {
    void (*close)(void *b);
    const char *(*location)(const void *b);
    enum myo_store_insert (*insert)(void *b, const struct myo_store_record *rec,
                                    char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err);
    enum myo_store_insert (*find_key)(void *b, const struct myo_store_record *rec,
                                      char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err);
    enum myo_status (*started)(void *b, const char *id, double started_at, int attempts,
                               uint64_t seq_reserved, const struct myo_store_event *event,
                               struct myo_error *err);
    enum myo_status (*reserve)(void *b, const char *id, uint64_t seq_reserved,
                               struct myo_error *err);
    enum myo_status (*requeue)(void *b, const char *id, int attempts, struct myo_error *err);
    enum myo_status (*cancel)(void *b, const char *id, struct myo_error *err);
    enum myo_status (*finish)(void *b, const struct myo_store_record *rec, struct myo_error *err);
    /* the shared queue (store.h): NULL in a backend for one daemon (SQLite) */
    enum myo_status (*finish_leased)(void *b, const struct myo_store_record *rec, const char *owner,
                                     bool *lost, struct myo_error *err);
    enum myo_status (*claim)(void *b, const char *owner, double lease_s, const char *id,
                             double started_at, struct myo_store_record **out,
                             struct myo_error *err);
    enum myo_status (*renew)(void *b, const char *owner, double lease_s,
                             void (*fn)(void *user, const char *id, bool cancel_requested),
                             void *user, struct myo_error *err);
    enum myo_status (*expire)(void *b, const char *owner, double lease_s, int max_attempts,
                              void (*fn)(void *user, const struct myo_store_record *rec),
                              void *user, long *requeued, struct myo_error *err);
    enum myo_status (*count_queued)(void *b, long *n, struct myo_error *err);
    enum myo_status (*progress)(void *b, const char *owner, const struct myo_store_record *rec,
                                bool *lost, struct myo_error *err);
    int (*wait)(void *b, double timeout_s, struct myo_error *err);
    enum myo_status (*load_pending)(void *b,
                                    void (*fn)(void *user, const struct myo_store_record *rec),
                                    void *user, struct myo_error *err);
    /* owner NULL: any owner's job; else only that owner's (another's is not read) */
    enum myo_status (*get)(void *b, const char *id, const char *owner,
                           struct myo_store_record **out, struct myo_error *err);
    enum myo_status (*list_owned)(void *b, const char *owner, long max,
                                  void (*fn)(void *user, const struct myo_store_summary *s),
                                  void *user, struct myo_error *err);
    enum myo_status (*prune)(void *b, double now, double max_age_s, long max_finished,
                             void (*fn)(void *user, const char *id), void *user, long *deleted,
                             struct myo_error *err);
    enum myo_status (*rewrite_requests)(void *b,
                                        char *(*fn)(void *user, const char *request, size_t len),
                                        void *user, long *rewritten, struct myo_error *err);
};

/** Each backend's open: *b its handle, *ops its table, both set only on success. */
enum myo_status myo_store_sqlite_open(const char *dir, void **b, const struct myo_store_ops **ops,
                                      struct myo_error *err);
enum myo_status myo_store_pg_open(const char *conninfo, void **b, const struct myo_store_ops **ops,
                                  struct myo_error *err);

/** The words of job.h read back: -1 for an unknown status or event type; an unknown reason
 *  reads as MYO_REASON_INTERNAL. */
int myo_store_parse_status(const char *s);
int myo_store_parse_reason(const char *s);
int myo_store_parse_event(const char *s);

#endif
