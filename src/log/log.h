/* src/log/log.h — JSON-lines logs on stderr, one object per line.
 *
 * Ownership: a struct myo_log_line is caller storage (usually on the stack) filled between
 * myo_log_begin() and myo_log_end(); keys must be static strings; values are copied.
 *
 * Every line has "ts" (RFC 3339 UTC, milliseconds), "level" and "msg", then the fields the
 * caller adds, in order. A line is written with a single write(2) of at most MYO_LOG_LINE_MAX
 * bytes, so lines from the daemon's threads and its worker processes never interleave; a field
 * that does not fit is dropped and "truncated":true is added. Request bodies are never logged.
 */
#ifndef MYO_LOG_LOG_H
#define MYO_LOG_LOG_H

#include <stdbool.h>
#include <stddef.h>

enum myo_log_level { MYO_LOG_DEBUG = 0, MYO_LOG_INFO, MYO_LOG_WARN, MYO_LOG_ERROR };

/* PIPE_BUF on Linux: one write(2) of this size to a pipe is atomic. */
#define MYO_LOG_LINE_MAX 4096

struct myo_log_line {
    bool on; /* the level is enabled: otherwise every call is a no-op */
    bool truncated;
    size_t len;
    char buf[MYO_LOG_LINE_MAX];
};

/** Lines below this level are dropped (default info). Set once, before any thread starts. */
void myo_log_set_level(enum myo_log_level level);
/** "debug", "info", "warn" or "error"; false for anything else. */
bool myo_log_parse_level(const char *name, enum myo_log_level *level);
bool myo_log_enabled(enum myo_log_level level);

void myo_log_begin(struct myo_log_line *line, enum myo_log_level level, const char *msg);
/** A string field; NULL writes null. At most 512 bytes of the value are kept. */
void myo_log_str(struct myo_log_line *line, const char *key, const char *value);
void myo_log_int(struct myo_log_line *line, const char *key, long long value);
/** A number with 3 decimals (durations in ms, seconds); non-finite writes null. */
void myo_log_num(struct myo_log_line *line, const char *key, double value);
void myo_log_bool(struct myo_log_line *line, const char *key, bool value);
/** Closes the object and writes the line to stderr. */
void myo_log_end(struct myo_log_line *line);

/** One-call form for a line with only a message. */
void myo_log(enum myo_log_level level, const char *msg);

/** The current wall-clock time as RFC 3339 UTC with milliseconds ("2025-01-31T12:00:00.000Z")
 *  into out (at least 25 bytes); t is seconds since the epoch. */
void myo_log_format_time(double t, char *out, size_t cap);
/** Seconds since the epoch (CLOCK_REALTIME) and a monotonic clock, in seconds. */
double myo_log_wall_s(void);
double myo_log_mono_s(void);

#endif
