/* src/log/log.c — JSON-lines logs on stderr (see log.h).
 *
 * DESIGN: the only state is the level threshold, written once by main() before any thread or
 * worker starts and read without a lock afterwards. Each line is assembled in caller storage
 * and leaves in one write(2) to fd 2, which is atomic up to PIPE_BUF bytes on a pipe, so the
 * daemon's threads and its worker processes (which inherit stderr) can log concurrently
 * without a lock. Strings are quoted by the codec (myo_codec_encode_string), which makes any
 * byte sequence valid JSON; that costs one allocation per string field, negligible next to the
 * write. Logging never fails loudly: a lost line is better than a stalled request.
 */
#include "log.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "myoshare/codec.h"

#define LOG_VALUE_MAX 512

static enum myo_log_level threshold = MYO_LOG_INFO;

static const char *const level_names[] = {"debug", "info", "warn", "error"};

void myo_log_set_level(enum myo_log_level level)
{
    threshold = level;
}

bool myo_log_parse_level(const char *name, enum myo_log_level *level)
{
    for (int i = 0; i < 4; i++) {
        if (strcmp(name, level_names[i]) == 0) {
            *level = (enum myo_log_level)i;
            return true;
        }
    }
    return false;
}

bool myo_log_enabled(enum myo_log_level level)
{
    return level >= threshold;
}

double myo_log_wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

double myo_log_mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void myo_log_format_time(double t, char *out, size_t cap)
{
    time_t secs = (time_t)floor(t);
    int ms = (int)((t - (double)secs) * 1000.0);
    if (ms > 999)
        ms = 999;
    if (ms < 0)
        ms = 0;
    struct tm tm;
    gmtime_r(&secs, &tm);
    char base[24];
    strftime(base, sizeof base, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(out, cap, "%s.%03dZ", base, ms);
}

/* Appends raw text if the whole of it fits with room for the closing "}\n" and a possible
 * ,"truncated":true; otherwise marks the line truncated. */
static void put(struct myo_log_line *l, const char *text, size_t n)
{
    const size_t reserve = sizeof ",\"truncated\":true}\n";
    if (l->len + n + reserve > sizeof l->buf) {
        l->truncated = true;
        return;
    }
    memcpy(l->buf + l->len, text, n);
    l->len += n;
}

/* ,"key": followed by value text, appended as one unit (all or nothing). */
static void field(struct myo_log_line *l, const char *key, const char *value)
{
    char head[80];
    int n = snprintf(head, sizeof head, ",\"%s\":", key);
    if (n < 0 || (size_t)n >= sizeof head)
        return;
    size_t vn = strlen(value);
    const size_t reserve = sizeof ",\"truncated\":true}\n";
    if (l->len + (size_t)n + vn + reserve > sizeof l->buf) {
        l->truncated = true;
        return;
    }
    put(l, head, (size_t)n);
    put(l, value, vn);
}

void myo_log_begin(struct myo_log_line *l, enum myo_log_level level, const char *msg)
{
    l->on = myo_log_enabled(level);
    l->truncated = false;
    l->len = 0;
    if (!l->on)
        return;
    char ts[32];
    myo_log_format_time(myo_log_wall_s(), ts, sizeof ts);
    char head[96];
    int n = snprintf(head, sizeof head, "{\"ts\":\"%s\",\"level\":\"%s\"", ts, level_names[level]);
    put(l, head, (size_t)n);
    myo_log_str(l, "msg", msg);
}

void myo_log_str(struct myo_log_line *l, const char *key, const char *value)
{
    if (!l->on)
        return;
    if (value == NULL) {
        field(l, key, "null");
        return;
    }
    char *q = myo_codec_encode_string(value, LOG_VALUE_MAX);
    if (q == NULL) {
        l->truncated = true;
        return;
    }
    field(l, key, q);
    free(q);
}

void myo_log_int(struct myo_log_line *l, const char *key, long long value)
{
    if (!l->on)
        return;
    char b[24];
    snprintf(b, sizeof b, "%lld", value);
    field(l, key, b);
}

void myo_log_num(struct myo_log_line *l, const char *key, double value)
{
    if (!l->on)
        return;
    char b[40];
    if (!isfinite(value) || fabs(value) > 1e15)
        snprintf(b, sizeof b, "null");
    else
        snprintf(b, sizeof b, "%.3f", value);
    field(l, key, b);
}

void myo_log_bool(struct myo_log_line *l, const char *key, bool value)
{
    if (!l->on)
        return;
    field(l, key, value ? "true" : "false");
}

void myo_log_end(struct myo_log_line *l)
{
    if (!l->on)
        return;
    /* put() always left room for this tail */
    if (l->truncated) {
        memcpy(l->buf + l->len, ",\"truncated\":true", 17);
        l->len += 17;
    }
    l->buf[l->len++] = '}';
    l->buf[l->len++] = '\n';
    size_t off = 0;
    while (off < l->len) {
        ssize_t w = write(STDERR_FILENO, l->buf + off, l->len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            break;
        off += (size_t)w;
    }
    l->on = false;
}

void myo_log(enum myo_log_level level, const char *msg)
{
    struct myo_log_line l;
    myo_log_begin(&l, level, msg);
    myo_log_end(&l);
}
