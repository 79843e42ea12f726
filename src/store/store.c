/* src/store/store.c — the public functions of store.h, forwarded to the chosen backend.
 *
 * DESIGN: a handle is the backend's table of functions and its own handle; nothing else is
 * kept here, so every guarantee (transactions, locking, thread safety) is the backend's.
 * myo_store_open() chooses: no url (or an empty one) is SQLite in cfg->dir; a PostgreSQL URI
 * (postgresql:// or postgres://) or a libpq keyword/value string (it has an '=') is
 * PostgreSQL; anything else is refused, so that a typo does not silently fall back to SQLite.
 */
#include "store_backend.h"

#include <stdlib.h>
#include <string.h>

struct myo_store {
    const struct myo_store_ops *ops;
    void *b;
};

bool myo_store_url_is_pg(const char *url)
{
    return url != NULL && (strncmp(url, "postgresql://", 13) == 0 ||
                           strncmp(url, "postgres://", 11) == 0 || strchr(url, '=') != NULL);
}

enum myo_status myo_store_open(const struct myo_store_config *cfg, struct myo_store **out,
                               struct myo_error *err)
{
    *out = NULL;
    bool sqlite = cfg->url == NULL || cfg->url[0] == '\0';
    if (!sqlite && !myo_store_url_is_pg(cfg->url))
        return myo_error_set(err, MYO_E_INVALID, "",
                             "unknown job store: a PostgreSQL connection string starts with "
                             "postgresql:// or postgres://, or is keyword=value pairs");
    struct myo_store *s = calloc(1, sizeof *s);
    if (s == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    enum myo_status st = sqlite ? myo_store_sqlite_open(cfg->dir, &s->b, &s->ops, err)
                                : myo_store_pg_open(cfg->url, &s->b, &s->ops, err);
    if (st != MYO_OK) {
        free(s);
        return st;
    }
    *out = s;
    return MYO_OK;
}

void myo_store_close(struct myo_store *s)
{
    if (s == NULL)
        return;
    s->ops->close(s->b);
    free(s);
}

const char *myo_store_location(const struct myo_store *s)
{
    return s->ops->location(s->b);
}

enum myo_store_insert myo_store_insert(struct myo_store *s, const struct myo_store_record *rec,
                                       char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    return s->ops->insert(s->b, rec, existing, err);
}

enum myo_store_insert myo_store_find_key(struct myo_store *s, const struct myo_store_record *rec,
                                         char existing[MYO_JOB_ID_LEN + 1], struct myo_error *err)
{
    return s->ops->find_key(s->b, rec, existing, err);
}

enum myo_status myo_store_started(struct myo_store *s, const char *id, double started_at,
                                  int attempts, uint64_t seq_reserved,
                                  const struct myo_store_event *event, struct myo_error *err)
{
    return s->ops->started(s->b, id, started_at, attempts, seq_reserved, event, err);
}

enum myo_status myo_store_reserve(struct myo_store *s, const char *id, uint64_t seq_reserved,
                                  struct myo_error *err)
{
    return s->ops->reserve(s->b, id, seq_reserved, err);
}

enum myo_status myo_store_requeue(struct myo_store *s, const char *id, int attempts,
                                  struct myo_error *err)
{
    return s->ops->requeue(s->b, id, attempts, err);
}

enum myo_status myo_store_cancel(struct myo_store *s, const char *id, struct myo_error *err)
{
    return s->ops->cancel(s->b, id, err);
}

enum myo_status myo_store_finish(struct myo_store *s, const struct myo_store_record *rec,
                                 struct myo_error *err)
{
    return s->ops->finish(s->b, rec, err);
}

bool myo_store_shared(const struct myo_store *s)
{
    return s != NULL && s->ops->claim != NULL;
}

static enum myo_status unsupported(struct myo_error *err)
{
    return myo_error_set(err, MYO_E_UNSUPPORTED, "",
                         "this job store serves one daemon: no shared queue");
}

enum myo_status myo_store_finish_leased(struct myo_store *s, const struct myo_store_record *rec,
                                        const char *owner, bool *lost, struct myo_error *err)
{
    *lost = false;
    return s->ops->finish_leased != NULL ? s->ops->finish_leased(s->b, rec, owner, lost, err)
                                         : unsupported(err);
}

enum myo_status myo_store_claim(struct myo_store *s, const char *owner, double lease_s,
                                const char *id, double started_at, struct myo_store_record **out,
                                struct myo_error *err)
{
    *out = NULL;
    return s->ops->claim != NULL ? s->ops->claim(s->b, owner, lease_s, id, started_at, out, err)
                                 : unsupported(err);
}

enum myo_status myo_store_renew(struct myo_store *s, const char *owner, double lease_s,
                                void (*fn)(void *user, const char *id, bool cancel_requested),
                                void *user, struct myo_error *err)
{
    return s->ops->renew != NULL ? s->ops->renew(s->b, owner, lease_s, fn, user, err)
                                 : unsupported(err);
}

enum myo_status myo_store_expire(struct myo_store *s, const char *owner, double lease_s,
                                 int max_attempts,
                                 void (*fn)(void *user, const struct myo_store_record *rec),
                                 void *user, long *requeued, struct myo_error *err)
{
    *requeued = 0;
    return s->ops->expire != NULL
               ? s->ops->expire(s->b, owner, lease_s, max_attempts, fn, user, requeued, err)
               : unsupported(err);
}

enum myo_status myo_store_progress(struct myo_store *s, const char *owner,
                                   const struct myo_store_record *rec, bool *lost,
                                   struct myo_error *err)
{
    *lost = false;
    return s->ops->progress != NULL ? s->ops->progress(s->b, owner, rec, lost, err)
                                    : unsupported(err);
}

enum myo_status myo_store_count_queued(struct myo_store *s, long *n, struct myo_error *err)
{
    *n = 0;
    return s->ops->count_queued != NULL ? s->ops->count_queued(s->b, n, err) : unsupported(err);
}

int myo_store_wait(struct myo_store *s, double timeout_s, struct myo_error *err)
{
    if (s->ops->wait == NULL) {
        unsupported(err);
        return -1;
    }
    return s->ops->wait(s->b, timeout_s, err);
}

enum myo_status myo_store_load_pending(struct myo_store *s,
                                       void (*fn)(void *user, const struct myo_store_record *rec),
                                       void *user, struct myo_error *err)
{
    return s->ops->load_pending(s->b, fn, user, err);
}

enum myo_status myo_store_get(struct myo_store *s, const char *id, struct myo_store_record **out,
                              struct myo_error *err)
{
    return s->ops->get(s->b, id, NULL, out, err);
}

enum myo_status myo_store_get_owned(struct myo_store *s, const char *id, const char *owner,
                                    struct myo_store_record **out, struct myo_error *err)
{
    return s->ops->get(s->b, id, owner, out, err);
}

enum myo_status myo_store_list_owned(struct myo_store *s, const char *owner, long max,
                                     void (*fn)(void *user, const struct myo_store_summary *sum),
                                     void *user, struct myo_error *err)
{
    return s->ops->list_owned(s->b, owner, max, fn, user, err);
}

enum myo_status myo_store_prune(struct myo_store *s, double now, double max_age_s,
                                long max_finished, void (*fn)(void *user, const char *id),
                                void *user, long *deleted, struct myo_error *err)
{
    return s->ops->prune(s->b, now, max_age_s, max_finished, fn, user, deleted, err);
}

enum myo_status myo_store_rewrite_requests(struct myo_store *s,
                                           char *(*fn)(void *user, const char *request, size_t len),
                                           void *user, long *rewritten, struct myo_error *err)
{
    return s->ops->rewrite_requests(s->b, fn, user, rewritten, err);
}

void myo_store_record_free(struct myo_store_record *r)
{
    if (r == NULL)
        return;
    free((char *)r->owner);
    free((char *)r->idem_key);
    free((char *)r->request);
    free((char *)r->message);
    free((char *)r->progress);
    free((char *)r->result);
    for (int i = 0; i < r->n_events; i++)
        free((char *)r->events[i].json);
    free((struct myo_store_event *)r->events);
    free(r);
}

int myo_store_parse_status(const char *s)
{
    for (int i = 0; s != NULL && i < MYO_JOB_STATUS_COUNT; i++)
        if (strcmp(myo_job_status_str((enum myo_job_status)i), s) == 0)
            return i;
    return -1;
}

int myo_store_parse_reason(const char *s)
{
    for (int i = 0; s != NULL && i < MYO_REASON_COUNT; i++)
        if (strcmp(myo_job_reason_str((enum myo_job_reason)i), s) == 0)
            return i;
    return MYO_REASON_INTERNAL;
}

int myo_store_parse_event(const char *s)
{
    for (int i = 0; s != NULL && i <= MYO_EVENT_CANCELLED; i++)
        if (strcmp(myo_event_type_str((enum myo_event_type)i), s) == 0)
            return i;
    return -1;
}
