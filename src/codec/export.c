/* src/codec/export.c — a result document as CSV or OpenSim storage (.sto) text (see
 * myoshare/codec.h, myo_codec_export_result).
 *
 * DESIGN: pure string building, no I/O. The input is the result JSON (the CLI's stdout line, the
 * service's stored result), read by a small pull reader that keeps only what the table needs
 * (time_s, the muscles' six series, moment_residual_nm; or, for the schedule, the stimulation
 * update times and the channels' values) and skips every other member without building a
 * tree: a result may hold 250000 samples x muscles (the default --max-output-values), about 1.5
 * million numbers, which as a cJSON tree would take some 120 MB. A number is kept as where its
 * text is (8 bytes, as a double would be: 12 MB) and copied into the table as written: the
 * encoder wrote the shortest text that reads back as the double, so a cell reads back as the
 * very double the JSON holds, and nothing is parsed or formatted again (measured on the largest
 * result the default limits allow, 83142 samples x 3 muscles, 32 MB of CSV: 1.8 s of CPU when
 * every number was read with strtod and printed again, 0.25 s copied, with `myoshare export`). A
 * number's text is checked against the JSON grammar, and read with strtod only when it could
 * overflow: when it has an exponent (the small residuals do) or more than 24 characters.
 */
#include <locale.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "myoshare/codec.h"

/* The six series of a muscle, in the result's member names. */
enum { S_EXC, S_ACT, S_RES, S_FAT, S_ACTV, S_FORCE, N_SERIES };
static const char *const series_names[N_SERIES] = {"excitation", "active",     "resting",
                                                   "fatigued",   "activation", "force_n"};

/* A number: where its text is in the document. */
struct span {
    uint32_t off, len;
};

struct dvec {
    struct span *v;
    size_t n, cap;
    bool seen;
};

struct rmuscle {
    char name[MYO_NAME_MAX];
    bool named;
    struct dvec s[N_SERIES];
};

struct rd {
    const char *s;
    size_t n, pos;
    bool bad, oom;
    char why[MYO_ERROR_MESSAGE_MAX];
    char ptr[MYO_ERROR_POINTER_MAX];
};

/* A channel of the stimulation schedules. */
struct rchannel {
    char label[MYO_NAME_MAX + 24]; /* "channel.pulse_width_us" */
    char unit[8];
    bool labelled;
    struct dvec value;
};

struct table {
    const char *doc; /* the document the spans point into */
    bool schedule;   /* MYO_EXPORT_SCHEDULE: read the schedules, skip the samples */
    struct dvec time, residual;
    int n_muscles;
    struct rmuscle m[MYO_MUSCLES_MAX];
    bool stim_seen;
    struct dvec stime;
    int n_channels;
    struct rchannel ch[MYO_MUSCLES_MAX];
};

static void rd_fail(struct rd *r, const char *ptr, const char *why)
{
    if (r->bad)
        return;
    r->bad = true;
    snprintf(r->why, sizeof r->why, "%s (byte %zu)", why, r->pos);
    snprintf(r->ptr, sizeof r->ptr, "%s", ptr);
}

static void ws(struct rd *r)
{
    while (r->pos < r->n && (r->s[r->pos] == ' ' || r->s[r->pos] == '\t' || r->s[r->pos] == '\n' ||
                             r->s[r->pos] == '\r'))
        r->pos++;
}

/* Consumes c (after white space) if it is next. */
static bool eat(struct rd *r, char c)
{
    ws(r);
    if (r->pos < r->n && r->s[r->pos] == c) {
        r->pos++;
        return true;
    }
    return false;
}

static void need(struct rd *r, char c, const char *ptr)
{
    if (!r->bad && !eat(r, c)) {
        char why[32];
        snprintf(why, sizeof why, "expected '%c'", c);
        rd_fail(r, ptr, why);
    }
}

/* A string; its raw bytes (escapes kept as written) into out, truncated to cap - 1. */
static void string(struct rd *r, char *out, size_t cap, const char *ptr)
{
    size_t k = 0;
    if (out != NULL && cap > 0)
        out[0] = '\0';
    if (!eat(r, '"')) {
        rd_fail(r, ptr, "expected a string");
        return;
    }
    while (r->pos < r->n && r->s[r->pos] != '"') {
        if (r->s[r->pos] == '\\')
            r->pos++;
        if (r->pos < r->n && out != NULL && k + 1 < cap)
            out[k++] = r->s[r->pos];
        r->pos++;
    }
    if (r->pos >= r->n) {
        rd_fail(r, ptr, "unterminated string");
        return;
    }
    r->pos++;
    if (out != NULL && cap > 0)
        out[k] = '\0';
}

/* Skips one value of any kind, nested containers included, without recursion. */
static void skip(struct rd *r, const char *ptr)
{
    ws(r);
    long depth = 0;
    do {
        if (r->pos >= r->n) {
            rd_fail(r, ptr, "unexpected end of the document");
            return;
        }
        char c = r->s[r->pos];
        if (c == '"') {
            string(r, NULL, 0, ptr);
            if (r->bad)
                return;
            continue;
        }
        if (c == '{' || c == '[')
            depth++;
        else if (c == '}' || c == ']')
            depth--;
        r->pos++;
        if (depth == 0 && c != '{' && c != '[' && c != '}' && c != ']') {
            /* a scalar: to the next delimiter */
            while (r->pos < r->n && strchr(",]} \t\r\n", r->s[r->pos]) == NULL)
                r->pos++;
        }
    } while (depth > 0);
}

/* Digits from *k on; returns how many. */
static size_t digits(const char *t, size_t n, size_t *k)
{
    size_t start = *k;
    while (*k < n && t[*k] >= '0' && t[*k] <= '9')
        (*k)++;
    return *k - start;
}

/* A JSON number (RFC 8259 §6) at the reader's position, as a span of the document. */
static bool number(struct rd *r, struct span *out, const char *ptr)
{
    ws(r);
    const char *t = r->s + r->pos;
    size_t n = r->n - r->pos, k = 0;
    bool ok = true, big = false;
    if (k < n && t[k] == '-')
        k++;
    size_t int_start = k, nd = digits(t, n, &k);
    ok = nd > 0 && !(nd > 1 && t[int_start] == '0');
    if (ok && k < n && t[k] == '.') {
        k++;
        ok = digits(t, n, &k) > 0;
    }
    if (ok && k < n && (t[k] == 'e' || t[k] == 'E')) {
        big = true;
        k++;
        if (k < n && (t[k] == '+' || t[k] == '-'))
            k++;
        ok = digits(t, n, &k) > 0;
    }
    if (!ok || k > 64 || r->pos + k > UINT32_MAX) {
        rd_fail(r, ptr, "expected a number");
        return false;
    }
    if (big || k > 24) {
        /* it could overflow: read it (strtod wants the locale's decimal point) */
        char buf[80];
        const char *dp = localeconv()->decimal_point;
        const char *dot = memchr(t, '.', k);
        if (dot != NULL && dp != NULL && strcmp(dp, ".") != 0 && strlen(dp) < 8)
            snprintf(buf, sizeof buf, "%.*s%s%.*s", (int)(dot - t), t, dp,
                     (int)(k - (size_t)(dot - t) - 1), dot + 1);
        else
            snprintf(buf, sizeof buf, "%.*s", (int)k, t);
        if (!isfinite(strtod(buf, NULL))) {
            rd_fail(r, ptr, "a number beyond the range of a double");
            return false;
        }
    }
    out->off = (uint32_t)r->pos;
    out->len = (uint32_t)k;
    r->pos += k;
    return true;
}

static bool push(struct rd *r, struct dvec *v, struct span x)
{
    if (v->n == v->cap) {
        size_t cap = v->cap < 64 ? 64 : v->cap * 2;
        struct span *p = realloc(v->v, cap * sizeof *p);
        if (p == NULL) {
            r->oom = true;
            r->bad = true;
            return false;
        }
        v->v = p;
        v->cap = cap;
    }
    v->v[v->n++] = x;
    return true;
}

/* An array of numbers. */
static void numbers(struct rd *r, struct dvec *v, const char *ptr)
{
    if (v->seen) {
        rd_fail(r, ptr, "duplicate member");
        return;
    }
    v->seen = true;
    need(r, '[', ptr);
    if (r->bad || eat(r, ']'))
        return;
    do {
        struct span x;
        if (!number(r, &x, ptr) || !push(r, v, x))
            return;
    } while (eat(r, ','));
    need(r, ']', ptr);
}

/* parent/key, truncated to fit */
static void join(char *out, size_t cap, const char *parent, const char *key)
{
    size_t a = strlen(parent), b = strlen(key);
    if (a > cap - 1)
        a = cap - 1;
    memcpy(out, parent, a);
    size_t k = a;
    if (k + 1 < cap)
        out[k++] = '/';
    if (b > cap - 1 - k)
        b = cap - 1 - k;
    memcpy(out + k, key, b);
    out[k + b] = '\0';
}

static void muscle(struct rd *r, struct rmuscle *m, const char *ptr)
{
    char key[64], p[MYO_ERROR_POINTER_MAX];
    need(r, '{', ptr);
    if (r->bad || eat(r, '}'))
        return;
    do {
        string(r, key, sizeof key, ptr);
        need(r, ':', ptr);
        if (r->bad)
            return;
        join(p, sizeof p, ptr, key);
        int q = 0;
        while (q < N_SERIES && strcmp(key, series_names[q]) != 0)
            q++;
        if (strcmp(key, "name") == 0) {
            string(r, m->name, sizeof m->name, p);
            m->named = true;
        } else if (q < N_SERIES) {
            numbers(r, &m->s[q], p);
        } else {
            skip(r, p);
        }
    } while (!r->bad && eat(r, ','));
    need(r, '}', ptr);
}

/* A channel's name, or its number as written, into out. */
static void name_or_number(struct rd *r, char *out, size_t cap, const char *ptr)
{
    ws(r);
    if (r->pos < r->n && r->s[r->pos] == '"') {
        string(r, out, cap, ptr);
        return;
    }
    size_t k = 0;
    while (r->pos < r->n && strchr("0123456789", r->s[r->pos]) != NULL) {
        if (k + 1 < cap)
            out[k++] = r->s[r->pos];
        r->pos++;
    }
    out[k] = '\0';
    if (k == 0)
        rd_fail(r, ptr, "expected a channel name or number");
}

static void channel(struct rd *r, struct rchannel *c, const char *ptr)
{
    char key[64], p[MYO_ERROR_POINTER_MAX], name[MYO_NAME_MAX] = "";
    need(r, '{', ptr);
    if (r->bad || eat(r, '}'))
        return;
    do {
        string(r, key, sizeof key, ptr);
        need(r, ':', ptr);
        if (r->bad)
            return;
        join(p, sizeof p, ptr, key);
        if (strcmp(key, "channel") == 0) {
            name_or_number(r, name, sizeof name, p);
            c->labelled = name[0] != '\0' && strpbrk(name, ",\"\r\n\t") == NULL;
        } else if (strcmp(key, "unit") == 0) {
            string(r, c->unit, sizeof c->unit, p);
        } else if (strcmp(key, "value") == 0) {
            numbers(r, &c->value, p);
        } else {
            skip(r, p);
        }
    } while (!r->bad && eat(r, ','));
    need(r, '}', ptr);
    const char *q = strcmp(c->unit, "us") == 0   ? "pulse_width_us"
                    : strcmp(c->unit, "mA") == 0 ? "current_ma"
                                                 : NULL;
    if (!r->bad && q == NULL)
        rd_fail(r, ptr, "a channel's unit is \"us\" or \"mA\"");
    else if (!r->bad && !c->labelled)
        rd_fail(r, ptr, "a channel has a name or number");
    else if (!r->bad)
        snprintf(c->label, sizeof c->label, "%s.%s", name, q);
}

static void stimulation(struct rd *r, struct table *t, const char *ptr)
{
    char key[64], p[MYO_ERROR_POINTER_MAX];
    t->stim_seen = true;
    need(r, '{', ptr);
    if (r->bad || eat(r, '}'))
        return;
    do {
        string(r, key, sizeof key, ptr);
        need(r, ':', ptr);
        if (r->bad)
            return;
        join(p, sizeof p, ptr, key);
        if (strcmp(key, "time_s") == 0) {
            numbers(r, &t->stime, p);
        } else if (strcmp(key, "channels") == 0 && t->n_channels == 0) {
            need(r, '[', p);
            if (r->bad || eat(r, ']'))
                continue;
            do {
                char cp[MYO_ERROR_POINTER_MAX];
                snprintf(cp, sizeof cp, "/stimulation/channels/%d", t->n_channels);
                if (t->n_channels == MYO_MUSCLES_MAX) {
                    rd_fail(r, cp, "more channels than a result can have");
                    return;
                }
                channel(r, &t->ch[t->n_channels++], cp);
            } while (!r->bad && eat(r, ','));
            need(r, ']', p);
        } else {
            skip(r, p);
        }
    } while (!r->bad && eat(r, ','));
    need(r, '}', ptr);
}

static void document(struct rd *r, struct table *t)
{
    char key[64], p[MYO_ERROR_POINTER_MAX];
    bool muscles_seen = false;
    need(r, '{', "");
    if (r->bad || eat(r, '}'))
        return;
    do {
        string(r, key, sizeof key, "");
        need(r, ':', "");
        if (r->bad)
            return;
        join(p, sizeof p, "", key);
        if (t->schedule) {
            ws(r);
            bool null = r->pos < r->n && r->s[r->pos] == 'n'; /* as absent */
            if (strcmp(key, "stimulation") == 0 && !t->stim_seen && !null)
                stimulation(r, t, p);
            else
                skip(r, p);
        } else if (strcmp(key, "time_s") == 0) {
            numbers(r, &t->time, p);
        } else if (strcmp(key, "moment_residual_nm") == 0) {
            numbers(r, &t->residual, p);
        } else if (strcmp(key, "muscles") == 0 && !muscles_seen) {
            muscles_seen = true;
            need(r, '[', p);
            if (r->bad || eat(r, ']'))
                continue;
            do {
                char mp[MYO_ERROR_POINTER_MAX];
                snprintf(mp, sizeof mp, "/muscles/%d", t->n_muscles);
                if (t->n_muscles == MYO_MUSCLES_MAX) {
                    rd_fail(r, mp, "more muscles than a result can have");
                    return;
                }
                muscle(r, &t->m[t->n_muscles++], mp);
            } while (!r->bad && eat(r, ','));
            need(r, ']', p);
        } else {
            skip(r, p);
        }
    } while (!r->bad && eat(r, ','));
    need(r, '}', "");
    ws(r);
    if (!r->bad && r->pos != r->n && !(r->pos + 1 == r->n && r->s[r->pos] == '\0'))
        rd_fail(r, "", "data after the result");
}

/* Every series is there and as long as time_s. */
static void check(struct rd *r, const struct table *t)
{
    char p[MYO_ERROR_POINTER_MAX];
    if (r->bad)
        return;
    if (t->schedule) {
        if (!t->stim_seen) {
            rd_fail(r, "/stimulation",
                    "the result has no stimulation schedules (no muscle of its request has a "
                    "channel)");
            return;
        }
        if (!t->stime.seen || t->stime.n == 0 || t->n_channels == 0) {
            rd_fail(r, "/stimulation", "a schedule has update times and channels");
            return;
        }
        for (int c = 0; c < t->n_channels; c++) {
            if (!t->ch[c].value.seen || t->ch[c].value.n != t->stime.n) {
                snprintf(p, sizeof p, "/stimulation/channels/%d/value", c);
                rd_fail(r, p, "missing, or not as long as stimulation/time_s");
                return;
            }
        }
        return;
    }
    if (!t->time.seen || t->time.n == 0) {
        rd_fail(r, "/time_s", "a result has at least one sample");
        return;
    }
    if (!t->residual.seen || t->residual.n != t->time.n) {
        rd_fail(r, "/moment_residual_nm", "missing, or not as long as time_s");
        return;
    }
    for (int i = 0; i < t->n_muscles; i++) {
        const struct rmuscle *m = &t->m[i];
        if (!m->named || m->name[0] == '\0') {
            snprintf(p, sizeof p, "/muscles/%d/name", i);
            rd_fail(r, p, "missing");
            return;
        }
        for (int q = 0; q < N_SERIES; q++) {
            if (!m->s[q].seen || m->s[q].n != t->time.n) {
                snprintf(p, sizeof p, "/muscles/%d/%s", i, series_names[q]);
                rd_fail(r, p, "missing, or not as long as time_s");
                return;
            }
        }
    }
}

/* ---- output ---- */

struct out {
    char *p;
    size_t len, cap;
    bool oom;
};

static void put(struct out *o, const char *s, size_t n)
{
    if (o->oom)
        return;
    if (o->len + n + 1 > o->cap) {
        size_t cap = o->cap < 4096 ? 4096 : o->cap;
        while (o->len + n + 1 > cap)
            cap *= 2;
        char *p = realloc(o->p, cap);
        if (p == NULL) {
            o->oom = true;
            return;
        }
        o->p = p;
        o->cap = cap;
    }
    memcpy(o->p + o->len, s, n);
    o->len += n;
    o->p[o->len] = '\0';
}

static void puts_(struct out *o, const char *s)
{
    put(o, s, strlen(s));
}

static void num(struct out *o, const char *doc, struct span x)
{
    put(o, doc + x.off, x.len);
}

/* A label M.quantity. */
static void label(struct out *o, const char *sep, const char *muscle, const char *quantity)
{
    puts_(o, sep);
    puts_(o, muscle);
    puts_(o, ".");
    puts_(o, quantity);
}

static void render_csv(struct out *o, const struct table *t)
{
    puts_(o, "time_s");
    for (int i = 0; i < t->n_muscles; i++)
        for (int q = 0; q < N_SERIES; q++)
            label(o, ",", t->m[i].name, series_names[q]);
    puts_(o, ",moment_residual_nm\r\n");
    for (size_t j = 0; j < t->time.n && !o->oom; j++) {
        num(o, t->doc, t->time.v[j]);
        for (int i = 0; i < t->n_muscles; i++)
            for (int q = 0; q < N_SERIES; q++) {
                put(o, ",", 1);
                num(o, t->doc, t->m[i].s[q].v[j]);
            }
        put(o, ",", 1);
        num(o, t->doc, t->residual.v[j]);
        put(o, "\r\n", 2);
    }
}

/* The .sto columns of a muscle: the excitation, then the states. */
static const int sto_series[] = {S_EXC, S_ACTV, S_ACT, S_RES, S_FAT};
#define STO_SERIES ((int)(sizeof sto_series / sizeof sto_series[0]))

static void render_sto(struct out *o, const struct table *t)
{
    char head[160];
    snprintf(head, sizeof head,
             "myoshare_excitations_and_states\nversion=1\nnRows=%zu\nnColumns=%d\n"
             "inDegrees=no\nendheader\n",
             t->time.n, 1 + STO_SERIES * t->n_muscles);
    puts_(o, head);
    puts_(o, "time");
    for (int i = 0; i < t->n_muscles; i++)
        for (int q = 0; q < STO_SERIES; q++)
            label(o, "\t", t->m[i].name, series_names[sto_series[q]]);
    put(o, "\n", 1);
    for (size_t j = 0; j < t->time.n && !o->oom; j++) {
        num(o, t->doc, t->time.v[j]);
        for (int i = 0; i < t->n_muscles; i++)
            for (int q = 0; q < STO_SERIES; q++) {
                put(o, "\t", 1);
                num(o, t->doc, t->m[i].s[sto_series[q]].v[j]);
            }
        put(o, "\n", 1);
    }
}

static void render_schedule(struct out *o, const struct table *t)
{
    puts_(o, "time_s");
    for (int c = 0; c < t->n_channels; c++) {
        put(o, ",", 1);
        puts_(o, t->ch[c].label);
    }
    puts_(o, "\r\n");
    for (size_t j = 0; j < t->stime.n && !o->oom; j++) {
        num(o, t->doc, t->stime.v[j]);
        for (int c = 0; c < t->n_channels; c++) {
            put(o, ",", 1);
            num(o, t->doc, t->ch[c].value.v[j]);
        }
        put(o, "\r\n", 2);
    }
}

static void table_free(struct table *t)
{
    free(t->time.v);
    free(t->residual.v);
    free(t->stime.v);
    for (int c = 0; c < MYO_MUSCLES_MAX; c++)
        free(t->ch[c].value.v);
    for (int i = 0; i < MYO_MUSCLES_MAX; i++)
        for (int q = 0; q < N_SERIES; q++)
            free(t->m[i].s[q].v);
    free(t);
}

char *myo_codec_export_result(const char *json, size_t len, enum myo_export_format format,
                              size_t *out_len, struct myo_error *err)
{
    if (format != MYO_EXPORT_CSV && format != MYO_EXPORT_STO && format != MYO_EXPORT_SCHEDULE) {
        myo_error_set(err, MYO_E_INTERNAL, "", "unknown export format %d", (int)format);
        return NULL;
    }
    struct table *t = calloc(1, sizeof *t); /* 64 muscles of arrays: off the stack */
    if (t == NULL) {
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory reading the result");
        return NULL;
    }
    struct rd r = {json, json != NULL ? len : 0, 0, false, false, "", ""};
    t->schedule = format == MYO_EXPORT_SCHEDULE;
    t->doc = json;
    /* a BOM is not part of a result the encoder wrote, but costs nothing to allow */
    if (r.n >= 3 && memcmp(json, "\xEF\xBB\xBF", 3) == 0)
        r.pos = 3;
    document(&r, t);
    check(&r, t);
    if (r.bad) {
        if (r.oom)
            myo_error_set(err, MYO_E_NOMEM, "", "out of memory reading the result");
        else if (t->schedule && !t->stim_seen && strcmp(r.ptr, "/stimulation") == 0)
            myo_error_set(err, MYO_E_PARSE, r.ptr,
                          "the result has no stimulation schedules (no muscle of its request "
                          "has a channel)");
        else
            myo_error_set(err, MYO_E_PARSE, r.ptr, "not a result document: %s", r.why);
        table_free(t);
        return NULL;
    }
    struct out o = {0};
    /* about 20 bytes a number */
    size_t cells = t->schedule ? t->stime.n * (size_t)(1 + t->n_channels)
                               : t->time.n * (size_t)(2 + N_SERIES * t->n_muscles);
    o.cap = cells * 20 + 1024;
    o.p = malloc(o.cap);
    if (o.p == NULL)
        o.oom = true;
    else
        o.p[0] = '\0';
    if (format == MYO_EXPORT_CSV)
        render_csv(&o, t);
    else if (format == MYO_EXPORT_STO)
        render_sto(&o, t);
    else
        render_schedule(&o, t);
    table_free(t);
    if (o.oom) {
        free(o.p);
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory rendering the result");
        return NULL;
    }
    myo_error_clear(err);
    if (out_len != NULL)
        *out_len = o.len;
    return o.p;
}

bool myo_codec_export_format(const char *name, enum myo_export_format *format)
{
    if (name == NULL)
        return false;
    if (strcmp(name, "csv") == 0)
        *format = MYO_EXPORT_CSV;
    else if (strcmp(name, "sto") == 0)
        *format = MYO_EXPORT_STO;
    else if (strcmp(name, "schedule") == 0)
        *format = MYO_EXPORT_SCHEDULE;
    else
        return false;
    return true;
}
