/* src/http/render.c — documents of the service (see render.h). Stateless. */
#include "render.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log/log.h"
#include "myoshare/codec.h"

static bool grow(struct myo_buf *b, size_t more)
{
    if (b->oom)
        return false;
    if (b->len + more < b->cap)
        return true;
    size_t cap = b->cap == 0 ? 1024 : b->cap;
    while (b->len + more >= cap)
        cap *= 2;
    char *p = realloc(b->p, cap);
    if (p == NULL) {
        b->oom = true;
        return false;
    }
    b->p = p;
    b->cap = cap;
    return true;
}

void myo_buf_put(struct myo_buf *b, const char *s, size_t n)
{
    if (!grow(b, n))
        return;
    memcpy(b->p + b->len, s, n);
    b->len += n;
    b->p[b->len] = '\0';
}

void myo_buf_puts(struct myo_buf *b, const char *s)
{
    myo_buf_put(b, s, strlen(s));
}

void myo_buf_printf(struct myo_buf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0 || !grow(b, (size_t)n))
        return;
    va_start(ap, fmt);
    vsnprintf(b->p + b->len, b->cap - b->len, fmt, ap);
    va_end(ap);
    b->len += (size_t)n;
}

void myo_buf_quoted(struct myo_buf *b, const char *s, size_t max)
{
    char *q = myo_codec_encode_string(s, max);
    if (q == NULL) {
        b->oom = true;
        return;
    }
    myo_buf_puts(b, q);
    free(q);
}

char *myo_buf_take(struct myo_buf *b, size_t *len)
{
    char *p = b->oom ? NULL : b->p;
    if (p == NULL) {
        free(b->p);
    } else if (len != NULL) {
        *len = b->len;
    }
    b->p = NULL;
    b->len = b->cap = 0;
    b->oom = false;
    return p;
}

void myo_buf_free(struct myo_buf *b)
{
    free(b->p);
    b->p = NULL;
    b->len = b->cap = 0;
}

static void put_time(struct myo_buf *b, const char *key, double t)
{
    if (t <= 0) {
        myo_buf_printf(b, ",\"%s\":null", key);
        return;
    }
    char ts[32];
    myo_log_format_time(t, ts, sizeof ts);
    myo_buf_printf(b, ",\"%s\":\"%s\"", key, ts);
}

/* A double as JSON, in the shortest of %.15g and %.17g that reads back exactly. */
static void put_number(struct myo_buf *b, const char *key, double v)
{
    if (!isfinite(v)) {
        myo_buf_printf(b, ",\"%s\":null", key);
        return;
    }
    char t[32];
    snprintf(t, sizeof t, "%.15g", v);
    if (strtod(t, NULL) != v)
        snprintf(t, sizeof t, "%.17g", v);
    myo_buf_printf(b, ",\"%s\":%s", key, t);
}

char *myo_render_job(const struct myo_job_view *v, size_t *len)
{
    struct myo_buf b = {0};
    myo_buf_printf(&b, "{\"id\":\"%s\",\"status\":\"%s\"", v->id, myo_job_status_str(v->status));
    put_time(&b, "created_at", v->created_at);
    put_time(&b, "started_at", v->started_at);
    put_time(&b, "finished_at", v->finished_at);
    put_number(&b, "time_limit_s", v->time_limit_s);
    myo_buf_printf(&b, ",\"attempts\":%d", v->attempts);
    myo_buf_printf(&b, ",\"cancel_requested\":%s", v->cancel_requested ? "true" : "false");
    myo_buf_printf(&b, ",\"last_event\":%llu,\"iterations\":%d", (unsigned long long)v->last_seq,
                   v->iterations);
    myo_buf_puts(&b, ",\"progress\":");
    if (v->progress != NULL)
        myo_buf_put(&b, v->progress->text, v->progress->len);
    else
        myo_buf_puts(&b, "null");
    if (v->status == MYO_JOB_FAILED) {
        myo_buf_printf(&b,
                       ",\"error\":{\"reason\":\"%s\",\"message\":", myo_job_reason_str(v->reason));
        myo_buf_quoted(&b, v->message, sizeof v->message);
        myo_buf_puts(&b, "}");
    }
    if (v->result != NULL) {
        myo_buf_puts(&b, ",\"result\":");
        myo_buf_put(&b, v->result->text, v->result->len);
    }
    myo_buf_puts(&b, "}");
    return myo_buf_take(&b, len);
}

char *myo_render_job_list(const struct myo_job_summary *jobs, long n, size_t *len)
{
    struct myo_buf b = {0};
    myo_buf_puts(&b, "{\"jobs\":[");
    for (long i = 0; i < n; i++) {
        myo_buf_printf(&b, "%s{\"id\":\"%s\",\"status\":\"%s\"", i > 0 ? "," : "", jobs[i].id,
                       myo_job_status_str(jobs[i].status));
        put_time(&b, "created_at", jobs[i].created_at);
        put_time(&b, "started_at", jobs[i].started_at);
        put_time(&b, "finished_at", jobs[i].finished_at);
        myo_buf_puts(&b, "}");
    }
    myo_buf_puts(&b, "]}");
    return myo_buf_take(&b, len);
}

char *myo_render_submitted(const char *id, size_t *len)
{
    struct myo_buf b = {0};
    myo_buf_printf(&b, "{\"id\":\"%s\",\"status\":\"queued\"}", id);
    return myo_buf_take(&b, len);
}

static void help_type(struct myo_buf *b, const char *name, const char *type, const char *help)
{
    myo_buf_printf(b, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
}

char *myo_render_metrics(const struct myo_metrics *m, size_t *len)
{
    struct myo_buf b = {0};
    const struct myo_jobs_stats *j = m->jobs;
    const struct myo_pool_stats *p = m->pool;
    const struct myo_http_stats *h = m->http;

    help_type(&b, "myoshare_build_info", "gauge", "Version of the running daemon.");
    myo_buf_printf(&b, "myoshare_build_info{version=\"%s\"} 1\n", m->version);
    help_type(&b, "myoshare_uptime_seconds", "gauge", "Seconds since the daemon started.");
    myo_buf_printf(&b, "myoshare_uptime_seconds %.3f\n", m->uptime_s);
    help_type(&b, "myoshare_ready", "gauge", "1 when /readyz answers 200.");
    myo_buf_printf(&b, "myoshare_ready %d\n", m->ready ? 1 : 0);
    help_type(&b, "myoshare_draining", "gauge", "1 after SIGTERM, while the daemon drains.");
    myo_buf_printf(&b, "myoshare_draining %d\n", m->draining ? 1 : 0);

    help_type(&b, "myoshare_jobs", "gauge", "Jobs in the job table, by status.");
    for (int s = 0; s < MYO_JOB_STATUS_COUNT; s++)
        myo_buf_printf(&b, "myoshare_jobs{status=\"%s\"} %ld\n",
                       myo_job_status_str((enum myo_job_status)s), j->by_status[s]);
    help_type(&b, "myoshare_jobs_submitted_total", "counter", "Jobs accepted.");
    myo_buf_printf(&b, "myoshare_jobs_submitted_total %ld\n", j->submitted_total);
    help_type(&b, "myoshare_jobs_finished_total", "counter", "Jobs that ended, by status.");
    for (int s = MYO_JOB_SUCCEEDED; s < MYO_JOB_STATUS_COUNT; s++)
        myo_buf_printf(&b, "myoshare_jobs_finished_total{status=\"%s\"} %ld\n",
                       myo_job_status_str((enum myo_job_status)s), j->finished_total[s]);
    help_type(&b, "myoshare_jobs_failed_total", "counter", "Failed jobs, by reason.");
    for (int r = MYO_REASON_TIME_LIMIT; r < MYO_REASON_COUNT; r++)
        myo_buf_printf(&b, "myoshare_jobs_failed_total{reason=\"%s\"} %ld\n",
                       myo_job_reason_str((enum myo_job_reason)r), j->failed_by_reason[r]);
    help_type(&b, "myoshare_jobs_rejected_total", "counter",
              "Submissions refused with 503, by reason.");
    myo_buf_printf(&b, "myoshare_jobs_rejected_total{reason=\"queue_full\"} %ld\n",
                   j->rejected_full_total);
    myo_buf_printf(&b, "myoshare_jobs_rejected_total{reason=\"draining\"} %ld\n",
                   j->rejected_draining_total);
    help_type(&b, "myoshare_jobs_forgotten_total", "counter",
              "Finished jobs dropped from the table (beyond --max-jobs).");
    myo_buf_printf(&b, "myoshare_jobs_forgotten_total %ld\n", j->evicted_total);
    help_type(&b, "myoshare_jobs_requeued_total", "counter",
              "Runs ended by a worker or daemon crash whose job was queued again.");
    myo_buf_printf(&b, "myoshare_jobs_requeued_total %ld\n", j->requeued_total);
    help_type(&b, "myoshare_jobs_pruned_total", "counter",
              "Finished jobs deleted from the store by retention.");
    myo_buf_printf(&b, "myoshare_jobs_pruned_total %ld\n", j->pruned_total);
    help_type(&b, "myoshare_store_errors_total", "counter",
              "Reads and writes of the job store that failed.");
    myo_buf_printf(&b, "myoshare_store_errors_total %ld\n", j->store_errors_total);
    help_type(&b, "myoshare_store_unsaved_jobs", "gauge",
              "Finished jobs whose final state the store has not taken yet (kept in memory).");
    myo_buf_printf(&b, "myoshare_store_unsaved_jobs %ld\n", j->unsaved);

    help_type(&b, "myoshare_queue_depth", "gauge", "Jobs waiting for a worker.");
    myo_buf_printf(&b, "myoshare_queue_depth %d\n", j->queue_depth);
    help_type(&b, "myoshare_queue_capacity", "gauge", "--queue-size.");
    myo_buf_printf(&b, "myoshare_queue_capacity %d\n", j->queue_capacity);

    help_type(&b, "myoshare_workers", "gauge", "--workers: worker processes configured.");
    myo_buf_printf(&b, "myoshare_workers %d\n", p->configured);
    help_type(&b, "myoshare_workers_alive", "gauge", "Worker processes that exist.");
    myo_buf_printf(&b, "myoshare_workers_alive %d\n", p->alive);
    help_type(&b, "myoshare_workers_ready", "gauge", "Workers ready for or running a job.");
    myo_buf_printf(&b, "myoshare_workers_ready %d\n", p->ready);
    help_type(&b, "myoshare_workers_busy", "gauge", "Workers running a job.");
    myo_buf_printf(&b, "myoshare_workers_busy %d\n", p->busy);
    help_type(&b, "myoshare_workers_spawned_total", "counter", "Worker processes started.");
    myo_buf_printf(&b, "myoshare_workers_spawned_total %ld\n", p->spawned_total);
    help_type(&b, "myoshare_worker_restarts_total", "counter",
              "Worker processes that ended unexpectedly or were killed, by reason.");
    for (int r = 0; r < MYO_RESTART_REASONS; r++)
        myo_buf_printf(&b, "myoshare_worker_restarts_total{reason=\"%s\"} %ld\n",
                       myo_restart_reason_str((enum myo_restart_reason)r), p->restarts_total[r]);

    help_type(&b, "myoshare_solve_duration_seconds", "histogram",
              "Wall time from a job's start on a worker to its end.");
    for (int i = 0; i < MYO_SOLVE_BUCKETS; i++)
        myo_buf_printf(&b, "myoshare_solve_duration_seconds_bucket{le=\"%g\"} %ld\n",
                       myo_solve_bucket_le[i], j->solve_buckets[i]);
    myo_buf_printf(&b, "myoshare_solve_duration_seconds_bucket{le=\"+Inf\"} %ld\n",
                   j->solve_buckets[MYO_SOLVE_BUCKETS]);
    myo_buf_printf(&b, "myoshare_solve_duration_seconds_sum %.6f\n", j->solve_sum_s);
    myo_buf_printf(&b, "myoshare_solve_duration_seconds_count %ld\n", j->solve_count);

    help_type(&b, "myoshare_http_requests_total", "counter",
              "HTTP requests answered by the daemon, by status code.");
    for (int c = 100; c < MYO_HTTP_CODES; c++)
        if (h->requests_by_code[c] > 0)
            myo_buf_printf(&b, "myoshare_http_requests_total{code=\"%d\"} %ld\n", c,
                           h->requests_by_code[c]);
    help_type(&b, "myoshare_http_connections", "gauge", "Open HTTP connections.");
    myo_buf_printf(&b, "myoshare_http_connections %ld\n", h->connections_open);
    help_type(&b, "myoshare_http_connections_total", "counter", "HTTP connections accepted.");
    myo_buf_printf(&b, "myoshare_http_connections_total %ld\n", h->connections_total);
    help_type(&b, "myoshare_http_streams", "gauge", "Open event streams.");
    myo_buf_printf(&b, "myoshare_http_streams %ld\n", h->streams_open);
    help_type(&b, "myoshare_http_deadline_closed_total", "counter",
              "Connections shut because a request did not arrive whole within the timeout.");
    myo_buf_printf(&b, "myoshare_http_deadline_closed_total %ld\n", h->deadline_closed_total);
    return myo_buf_take(&b, len);
}

size_t myo_render_event_head(char *out, size_t cap, bool sse, uint64_t seq,
                             enum myo_event_type type)
{
    if (!sse) {
        out[0] = '\0';
        return 0;
    }
    int n = snprintf(out, cap, "id: %llu\nevent: %s\ndata: ", (unsigned long long)seq,
                     myo_event_type_str(type));
    return n < 0 ? 0 : (size_t)n < cap ? (size_t)n : cap - 1;
}

const char *myo_render_event_tail(bool sse)
{
    return sse ? "\n\n" : "\n";
}

const char *myo_render_heartbeat(bool sse)
{
    return sse ? ": heartbeat\n\n" : "{\"type\":\"heartbeat\"}\n";
}
