/* src/codec/codec.c — JSON requests to struct myo_problem, results to JSON (see myoshare/codec.h).
 *
 * DESIGN: the only file that includes cJSON. Decoding runs in three steps:
 *   1. a strict RFC 8259 scan of the raw bytes (cJSON alone is lax: it accepts "01", "1.",
 *      control characters and invalid UTF-8 in strings, truncates strings at \u0000 and silently
 *      stops at 63 characters of a number); the scan gives the byte offset of the first fault;
 *   2. cJSON builds the tree, which is walked field by field with case-sensitive keys, unknown
 *      and duplicate keys rejected, and copied into a local struct myo_problem; the tree is
 *      deleted before returning;
 *   3. myo_problem_validate() checks the ranges; its errors are merged with the decoder's,
 *      dropping those about a field the decoder already reported (a field of the wrong type is
 *      left at its default and must not also be reported as out of range).
 * The caller's problem is written only when the whole request is valid; the caller's error list
 * is overwritten (not appended to) on every call.
 *
 * Encoding does not use cJSON: cJSON 1.7.15 prints doubles with %1.15g and an approximate
 * equality test, so it does not round-trip, and it turns non-finite numbers into null. A small
 * writer emits the shortest text that strtod() reads back to the same double, sanitises
 * strings to valid UTF-8, and reports the RFC 6901 pointer of the first non-finite number.
 */
#include "myoshare/codec.h"

#include "codec_internal.h"

#include <cjson/cJSON.h>
#include <limits.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The request is at most 4 levels deep; anything much deeper is hostile. */
#define JSON_DEPTH_MAX 64
/* cJSON 1.7.15 copies at most 63 characters of a number before calling strtod. */
#define JSON_NUMBER_MAX 63

/* ================================ 1. strict scan ================================ */

struct scan {
    const unsigned char *s;
    size_t len;
    size_t pos;
    const char *why;
    size_t values; /* JSON values seen */
};

static bool scan_fail(struct scan *sc, const char *why)
{
    sc->why = why;
    return false;
}

static void scan_ws(struct scan *sc)
{
    while (sc->pos < sc->len) {
        unsigned char c = sc->s[sc->pos];
        if (c != ' ' && c != '\t' && c != '\n' && c != '\r')
            break;
        sc->pos++;
    }
}

static bool scan_literal(struct scan *sc, const char *lit)
{
    size_t n = strlen(lit);
    if (sc->len - sc->pos < n || memcmp(sc->s + sc->pos, lit, n) != 0)
        return scan_fail(sc, "invalid literal (expected true, false or null)");
    sc->pos += n;
    return true;
}

static int hex4(const unsigned char *p)
{
    int v = 0;
    for (int i = 0; i < 4; i++) {
        int c = p[i], d;
        if (c >= '0' && c <= '9')
            d = c - '0';
        else if (c >= 'a' && c <= 'f')
            d = c - 'a' + 10;
        else if (c >= 'A' && c <= 'F')
            d = c - 'A' + 10;
        else
            return -1;
        v = v * 16 + d;
    }
    return v;
}

static bool scan_escape_u(struct scan *sc)
{
    /* sc->pos is at the 'u' of \uXXXX */
    if (sc->len - sc->pos < 5)
        return scan_fail(sc, "truncated \\u escape");
    int cp = hex4(sc->s + sc->pos + 1);
    if (cp < 0)
        return scan_fail(sc, "\\u must be followed by 4 hex digits");
    if (cp == 0)
        return scan_fail(sc, "\\u0000 is not accepted in strings");
    if (cp >= 0xDC00 && cp <= 0xDFFF)
        return scan_fail(sc, "unpaired UTF-16 low surrogate");
    sc->pos += 5;
    if (cp >= 0xD800 && cp <= 0xDBFF) {
        if (sc->len - sc->pos < 6 || sc->s[sc->pos] != '\\' || sc->s[sc->pos + 1] != 'u')
            return scan_fail(sc, "unpaired UTF-16 high surrogate");
        int lo = hex4(sc->s + sc->pos + 2);
        if (lo < 0xDC00 || lo > 0xDFFF)
            return scan_fail(sc, "unpaired UTF-16 high surrogate");
        sc->pos += 6;
    }
    return true;
}

/* Length of the valid UTF-8 sequence at p (at most n bytes available), 0 if invalid. */
static size_t utf8_len(const unsigned char *p, size_t n)
{
    unsigned char c = p[0];
    size_t len;
    unsigned lo = 0x80, hi = 0xBF; /* range of the second byte */
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF) {
        len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        if (c == 0xE0)
            lo = 0xA0; /* overlong */
        if (c == 0xED)
            hi = 0x9F; /* UTF-16 surrogates */
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        if (c == 0xF0)
            lo = 0x90; /* overlong */
        if (c == 0xF4)
            hi = 0x8F; /* above U+10FFFF */
    } else {
        return 0;
    }
    if (n < len || p[1] < lo || p[1] > hi)
        return 0;
    for (size_t i = 2; i < len; i++)
        if (p[i] < 0x80 || p[i] > 0xBF)
            return 0;
    return len;
}

static bool scan_string(struct scan *sc)
{
    sc->pos++; /* opening quote */
    for (;;) {
        if (sc->pos >= sc->len)
            return scan_fail(sc, "unterminated string");
        unsigned char c = sc->s[sc->pos];
        if (c == '"') {
            sc->pos++;
            return true;
        }
        if (c == '\\') {
            sc->pos++;
            if (sc->pos >= sc->len)
                return scan_fail(sc, "unterminated string");
            switch (sc->s[sc->pos]) {
            case '"':
            case '\\':
            case '/':
            case 'b':
            case 'f':
            case 'n':
            case 'r':
            case 't':
                sc->pos++;
                break;
            case 'u':
                if (!scan_escape_u(sc))
                    return false;
                break;
            default:
                return scan_fail(sc, "invalid escape sequence in string");
            }
            continue;
        }
        if (c < 0x20)
            return scan_fail(sc, "control character in string (must be escaped)");
        size_t n = utf8_len(sc->s + sc->pos, sc->len - sc->pos);
        if (n == 0)
            return scan_fail(sc, "invalid UTF-8 in string");
        sc->pos += n;
    }
}

static bool scan_digits(struct scan *sc, size_t start)
{
    if (sc->pos >= sc->len || sc->s[sc->pos] < '0' || sc->s[sc->pos] > '9')
        return scan_fail(sc, "invalid number (a digit is missing)");
    while (sc->pos < sc->len && sc->s[sc->pos] >= '0' && sc->s[sc->pos] <= '9') {
        sc->pos++;
        if (sc->pos - start > JSON_NUMBER_MAX)
            return scan_fail(sc, "number longer than 63 characters");
    }
    return true;
}

static bool scan_number(struct scan *sc)
{
    size_t start = sc->pos;
    if (sc->s[sc->pos] == '-')
        sc->pos++;
    if (sc->pos < sc->len && sc->s[sc->pos] == '0')
        sc->pos++; /* RFC 8259: no leading zeros; "01" fails at the caller's next token */
    else if (!scan_digits(sc, start))
        return false;
    if (sc->pos < sc->len && sc->s[sc->pos] == '.') {
        sc->pos++;
        if (!scan_digits(sc, start))
            return false;
    }
    if (sc->pos < sc->len && (sc->s[sc->pos] == 'e' || sc->s[sc->pos] == 'E')) {
        sc->pos++;
        if (sc->pos < sc->len && (sc->s[sc->pos] == '+' || sc->s[sc->pos] == '-'))
            sc->pos++;
        if (!scan_digits(sc, start))
            return false;
    }
    return true;
}

static bool scan_value(struct scan *sc, int depth)
{
    sc->values++;
    scan_ws(sc);
    if (sc->pos >= sc->len)
        return scan_fail(sc, "unexpected end of input");
    unsigned char c = sc->s[sc->pos];
    if (c == '{' || c == '[') {
        unsigned char close = c == '{' ? '}' : ']';
        if (depth >= JSON_DEPTH_MAX)
            return scan_fail(sc, "nested deeper than 64 levels");
        sc->pos++;
        scan_ws(sc);
        if (sc->pos < sc->len && sc->s[sc->pos] == close) {
            sc->pos++;
            return true;
        }
        for (;;) {
            if (c == '{') {
                scan_ws(sc);
                if (sc->pos >= sc->len || sc->s[sc->pos] != '"')
                    return scan_fail(sc, "expected a string key");
                if (!scan_string(sc))
                    return false;
                scan_ws(sc);
                if (sc->pos >= sc->len || sc->s[sc->pos] != ':')
                    return scan_fail(sc, "expected ':' after the key");
                sc->pos++;
            }
            if (!scan_value(sc, depth + 1))
                return false;
            scan_ws(sc);
            if (sc->pos < sc->len && sc->s[sc->pos] == ',') {
                sc->pos++;
                continue;
            }
            if (sc->pos < sc->len && sc->s[sc->pos] == close) {
                sc->pos++;
                return true;
            }
            return scan_fail(sc, c == '{' ? "expected ',' or '}'" : "expected ',' or ']'");
        }
    }
    if (c == '"')
        return scan_string(sc);
    if (c == 't')
        return scan_literal(sc, "true");
    if (c == 'f')
        return scan_literal(sc, "false");
    if (c == 'n')
        return scan_literal(sc, "null");
    if (c == '-' || (c >= '0' && c <= '9'))
        return scan_number(sc);
    return scan_fail(sc, "unexpected character");
}

/* The whole input must be one JSON value (after an optional UTF-8 BOM) and whitespace. */
static bool scan_document(struct scan *sc)
{
    if (sc->len >= 3 && memcmp(sc->s, "\xEF\xBB\xBF", 3) == 0)
        sc->pos = 3;
    if (!scan_value(sc, 0))
        return false;
    scan_ws(sc);
    if (sc->pos != sc->len)
        return scan_fail(sc, "unexpected data after the JSON value");
    return true;
}

/* ================================ 2. tree walking ================================ */

struct dec {
    struct myo_error_list errors;
    const struct myo_codec_jobs *jobs; /* resolves initial_state "after_job"; NULL: none */
    /* pointers whose validation errors would only repeat a decoding error */
    const char *suppress[4];
    int n_suppress;
};

static void derr(struct dec *d, enum myo_status code, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void derr(struct dec *d, enum myo_status code, const char *pointer, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    myo_error_list_vadd(&d->errors, code, pointer, fmt, ap);
    va_end(ap);
}

/* parent + "/" + key, with RFC 6901 escaping (~ -> ~0, / -> ~1); truncated to fit. */
static void ptr_key(char *out, size_t cap, const char *parent, const char *key)
{
    size_t n = (size_t)snprintf(out, cap, "%s/", parent);
    for (const char *k = key; *k != '\0' && n + 3 < cap; k++) {
        if (*k == '~' || *k == '/') {
            out[n++] = '~';
            out[n++] = *k == '~' ? '0' : '1';
        } else {
            out[n++] = *k;
        }
    }
    if (n < cap)
        out[n] = '\0';
}

static void ptr_index(char *out, size_t cap, const char *parent, int i)
{
    snprintf(out, cap, "%s/%d", parent, i);
}

#define PTR_KEY(buf, parent, key) (ptr_key(buf, sizeof buf, parent, key), buf)

static const char *type_name(const cJSON *item)
{
    if (cJSON_IsNumber(item))
        return "a number";
    if (cJSON_IsString(item))
        return "a string";
    if (cJSON_IsObject(item))
        return "an object";
    if (cJSON_IsArray(item))
        return "an array";
    if (cJSON_IsBool(item))
        return "a boolean";
    if (cJSON_IsNull(item))
        return "null";
    return "an unknown value";
}

/* Shortest decimal text that strtod() reads back as x (finite x), in the C locale's syntax. */
static int fmt_double(char out[32], double x)
{
    if (x == 0.0) {
        strcpy(out, signbit(x) ? "-0" : "0");
        return signbit(x) ? 2 : 1;
    }
    if (fabs(x) < 1e15 && x == (double)(long long)x) {
        /* integers: no printf, which matters for the long arrays of a result */
        long long v = (long long)x;
        char tmp[24];
        int n = 0, k = 0;
        unsigned long long u = v < 0 ? (unsigned long long)(-v) : (unsigned long long)v;
        do {
            tmp[n++] = (char)('0' + u % 10);
            u /= 10;
        } while (u != 0);
        if (v < 0)
            out[k++] = '-';
        while (n > 0)
            out[k++] = tmp[--n];
        out[k] = '\0';
        return k;
    }
    int n = 0;
    for (int prec = 15; prec <= 17; prec++) {
        n = snprintf(out, 32, "%.*g", prec, x);
        if (strtod(out, NULL) == x)
            break;
    }
    /* a host program may have set LC_NUMERIC: JSON wants '.' */
    const char *dp = localeconv()->decimal_point;
    if (dp != NULL && strcmp(dp, ".") != 0 && dp[0] != '\0') {
        char *at = strstr(out, dp);
        if (at != NULL) {
            size_t dl = strlen(dp);
            *at = '.';
            memmove(at + 1, at + dl, strlen(at + dl) + 1);
            n -= (int)dl - 1;
        }
    }
    return n;
}

static const char *numtxt(char buf[32], double x)
{
    if (isfinite(x))
        fmt_double(buf, x);
    else
        snprintf(buf, 32, "%g", x);
    return buf;
}

/* For src/codec/sweep.c (codec_internal.h): the same strict scan and the same number text. */
bool myo_codec_scan_(const char *json, size_t len, size_t *values, size_t *at, const char **why)
{
    struct scan sc = {(const unsigned char *)json, len, 0, NULL, 0};
    bool ok = json != NULL && scan_document(&sc);
    *values = sc.values;
    *at = sc.pos;
    *why = json == NULL ? "no input" : sc.why;
    return ok;
}

int myo_codec_format_double_(char out[32], double x)
{
    return fmt_double(out, x);
}

/* Checks that item is an object whose keys are all in keys[]; found[k] receives the member
 * named keys[k] or NULL. Unknown and duplicate keys are errors (cJSON would keep both). */
static bool get_object(struct dec *d, const cJSON *obj, const char *ptr, const char *const *keys,
                       int nkeys, const cJSON **found)
{
    for (int k = 0; k < nkeys; k++)
        found[k] = NULL;
    if (!cJSON_IsObject(obj)) {
        derr(d, MYO_E_INVALID, ptr, "expected an object, got %s", type_name(obj));
        return false;
    }
    for (const cJSON *c = obj->child; c != NULL; c = c->next) {
        int k = 0;
        while (k < nkeys && strcmp(keys[k], c->string) != 0)
            k++;
        char p[MYO_ERROR_POINTER_MAX];
        if (k == nkeys) {
            char allowed[MYO_ERROR_MESSAGE_MAX] = "";
            size_t n = 0;
            for (int j = 0; j < nkeys && n < sizeof allowed; j++)
                n += (size_t)snprintf(allowed + n, sizeof allowed - n, "%s%s", j ? ", " : "",
                                      keys[j]);
            derr(d, MYO_E_INVALID, PTR_KEY(p, ptr, c->string), "unknown key; allowed keys: %s",
                 allowed);
        } else if (found[k] != NULL) {
            derr(d, MYO_E_INVALID, PTR_KEY(p, ptr, c->string),
                 "duplicate key (each key may appear once)");
        } else {
            found[k] = c;
        }
    }
    return true;
}

static void need(struct dec *d, const cJSON *item, const char *ptr)
{
    if (item == NULL)
        derr(d, MYO_E_INVALID, ptr, "is required");
}

/* The get_* functions leave *out unchanged when the member is absent (item NULL). */
static void get_double(struct dec *d, const cJSON *item, const char *ptr, double *out)
{
    if (item == NULL)
        return;
    if (!cJSON_IsNumber(item)) {
        derr(d, MYO_E_INVALID, ptr, "expected a number, got %s", type_name(item));
        return;
    }
    if (!isfinite(item->valuedouble)) {
        derr(d, MYO_E_INVALID, ptr, "expected a finite number (the value overflows a double)");
        return;
    }
    *out = item->valuedouble;
}

static void get_int(struct dec *d, const cJSON *item, const char *ptr, int *out)
{
    char b[32];
    if (item == NULL)
        return;
    if (!cJSON_IsNumber(item)) {
        derr(d, MYO_E_INVALID, ptr, "expected an integer, got %s", type_name(item));
        return;
    }
    double v = item->valuedouble;
    if (!isfinite(v)) {
        derr(d, MYO_E_INVALID, ptr, "expected an integer (the value overflows a double)");
        return;
    }
    if (v != floor(v)) {
        derr(d, MYO_E_INVALID, ptr, "expected an integer, got %s", numtxt(b, v));
        return;
    }
    if (v < (double)INT_MIN || v > (double)INT_MAX) {
        derr(d, MYO_E_INVALID, ptr, "expected an integer in [%d, %d], got %s", INT_MIN, INT_MAX,
             numtxt(b, v));
        return;
    }
    *out = (int)v;
}

static const char *get_string(struct dec *d, const cJSON *item, const char *ptr)
{
    if (item == NULL)
        return NULL;
    if (!cJSON_IsString(item) || item->valuestring == NULL) {
        derr(d, MYO_E_INVALID, ptr, "expected a string, got %s", type_name(item));
        return NULL;
    }
    return item->valuestring;
}

/* Matches a string member against names[0..n-1]; *out = the index. */
static void get_enum(struct dec *d, const cJSON *item, const char *ptr, const char *const *names,
                     int n, int *out)
{
    const char *s = get_string(d, item, ptr);
    if (s == NULL)
        return;
    for (int i = 0; i < n; i++) {
        if (strcmp(s, names[i]) == 0) {
            *out = i;
            return;
        }
    }
    char allowed[MYO_ERROR_MESSAGE_MAX] = "";
    size_t len = 0;
    for (int i = 0; i < n && len < sizeof allowed; i++)
        len += (size_t)snprintf(allowed + len, sizeof allowed - len, "%s\"%s\"", i ? ", " : "",
                                names[i]);
    derr(d, MYO_E_INVALID, ptr, "must be one of %s", allowed);
}

/* Enum spellings, in enum order; test_codec checks them against the *_str() functions. */
static const char *const objective_names[] = {"activation", "fatigue", "static_activation",
                                              "endurance"};
static const char *const method_names[] = {"collocation", "fourier"};
static const char *const initial_names[] = {"holding", "rest", "given"};
static const char *const order_names[] = {"normal", "reverse"};
static const char *const linear_solver_names[] = {"auto", "frontal", "mumps"};
#define COUNT(a) ((int)(sizeof(a) / sizeof((a)[0])))

/* ================================ 3. the request ================================ */

static void decode_fatigue(struct dec *d, const cJSON *item, const char *ptr,
                           struct myo_fatigue_params *f)
{
    static const char *const keys[] = {"kf", "kr", "ld", "lr"};
    const cJSON *m[COUNT(keys)];
    char p[MYO_ERROR_POINTER_MAX];
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    get_double(d, m[0], PTR_KEY(p, ptr, "kf"), &f->kf);
    get_double(d, m[1], PTR_KEY(p, ptr, "kr"), &f->kr);
    get_double(d, m[2], PTR_KEY(p, ptr, "ld"), &f->ld);
    get_double(d, m[3], PTR_KEY(p, ptr, "lr"), &f->lr);
}

static void decode_recruitment(struct dec *d, const cJSON *item, const char *ptr,
                               struct myo_recruitment *r)
{
    static const char *const keys[] = {"order", "a", "b"};
    const cJSON *m[COUNT(keys)];
    char p[MYO_ERROR_POINTER_MAX];
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    int order = (int)r->order;
    get_enum(d, m[0], PTR_KEY(p, ptr, "order"), order_names, COUNT(order_names), &order);
    r->order = (enum myo_recruitment_order)order;
    get_double(d, m[1], PTR_KEY(p, ptr, "a"), &r->a);
    get_double(d, m[2], PTR_KEY(p, ptr, "b"), &r->b);
}

/* {"threshold": .., "saturation": ..} of a channel's pulse width or current */
static void decode_stim_range(struct dec *d, const cJSON *item, const char *ptr,
                              struct myo_stimulation *st)
{
    static const char *const keys[] = {"threshold", "saturation"};
    const cJSON *m[COUNT(keys)];
    char p[MYO_ERROR_POINTER_MAX];
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    need(d, m[0], PTR_KEY(p, ptr, "threshold"));
    get_double(d, m[0], p, &st->threshold);
    need(d, m[1], PTR_KEY(p, ptr, "saturation"));
    get_double(d, m[1], p, &st->saturation);
}

/* muscles[i].stimulation: {"channel": name or number, "frequency_hz", and one of
 * "pulse_width_us" or "current_ma"}; validation checks the values (problem.c). */
static void decode_stimulation(struct dec *d, const cJSON *item, const char *ptr,
                               struct myo_stimulation *st)
{
    static const char *const keys[] = {"channel", "frequency_hz", "pulse_width_us", "current_ma"};
    const cJSON *m[COUNT(keys)];
    char p[MYO_ERROR_POINTER_MAX], b[32];
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    st->enabled = true;
    need(d, m[0], PTR_KEY(p, ptr, "channel"));
    if (cJSON_IsNumber(m[0])) {
        double v = m[0]->valuedouble;
        if (!isfinite(v) || v != floor(v) || v < 0.0 || v > 1e6)
            derr(d, MYO_E_INVALID, p, "a channel number must be an integer in [0, 1000000], got %s",
                 numtxt(b, v));
        else {
            snprintf(st->channel, sizeof st->channel, "%.0f", v);
            st->channel_is_number = true;
        }
    } else if (m[0] != NULL) {
        const char *name = cJSON_IsString(m[0]) ? m[0]->valuestring : NULL;
        if (name == NULL)
            derr(d, MYO_E_INVALID, p, "expected a string (a name) or an integer, got %s",
                 type_name(m[0]));
        else if (strlen(name) >= MYO_NAME_MAX)
            derr(d, MYO_E_INVALID, p, "must be shorter than %d characters, got %zu bytes",
                 MYO_NAME_MAX, strlen(name));
        else
            memcpy(st->channel, name, strlen(name) + 1);
    }
    need(d, m[1], PTR_KEY(p, ptr, "frequency_hz"));
    get_double(d, m[1], p, &st->frequency_hz);
    if (m[2] != NULL && m[3] != NULL) {
        derr(d, MYO_E_INVALID, PTR_KEY(p, ptr, "current_ma"),
             "give either pulse_width_us or current_ma (what the stimulator modulates), not both");
    } else if (m[2] != NULL) {
        st->quantity = MYO_STIM_PULSE_WIDTH;
        decode_stim_range(d, m[2], PTR_KEY(p, ptr, "pulse_width_us"), st);
    } else if (m[3] != NULL) {
        st->quantity = MYO_STIM_CURRENT;
        decode_stim_range(d, m[3], PTR_KEY(p, ptr, "current_ma"), st);
    } else {
        derr(d, MYO_E_INVALID, PTR_KEY(p, ptr, "pulse_width_us"),
             "is required (or current_ma): the modulated quantity at threshold and saturation");
    }
}

static void decode_arm_fn(struct dec *d, const cJSON *const *m, const char *ptr,
                          struct myo_moment_arm_fn *f);

/* muscles[i].moment_arm_m: a number (the arm at the hold angle), or the arm as a polynomial in
 * the elbow angle, {"coefficients_m": [c0, c1, ...], "angle_unit": "deg" | "rad", "origin",
 * "range": [low, high]}; validation checks the values and the arm at the angle (problem.c). */
static void decode_moment_arm(struct dec *d, const cJSON *item, const char *ptr,
                              struct myo_muscle *mu)
{
    static const char *const keys[] = {"coefficients_m", "angle_unit", "origin", "range"};
    const cJSON *m[COUNT(keys)];
    if (item == NULL || cJSON_IsNumber(item)) {
        get_double(d, item, ptr, &mu->moment_arm_m);
        return;
    }
    if (!cJSON_IsObject(item)) {
        derr(d, MYO_E_INVALID, ptr,
             "expected a number (m) or an object (a polynomial in the elbow angle), got %s",
             type_name(item));
        return;
    }
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    int before = d->errors.count;
    decode_arm_fn(d, m, ptr, &mu->arm);
    if (d->errors.count != before) {
        /* reported: validation would only add "must be in (0, 1]" for the constant in its
         * place; the problem is not published anyway */
        mu->arm.n_coef = 0;
        mu->moment_arm_m = 1.0;
    }
}

static void decode_arm_fn(struct dec *d, const cJSON *const *m, const char *ptr,
                          struct myo_moment_arm_fn *f)
{
    static const char *const units[] = {"deg", "rad"};
    char p[MYO_ERROR_POINTER_MAX], q[MYO_ERROR_POINTER_MAX + 16];
    need(d, m[0], PTR_KEY(p, ptr, "coefficients_m"));
    need(d, m[1], PTR_KEY(p, ptr, "angle_unit"));
    int unit = 0;
    get_enum(d, m[1], p, units, COUNT(units), &unit);
    f->radians = unit == 1;
    f->origin = 0.0;
    f->range_lo = 0.0;
    f->range_hi = f->radians ? M_PI : 180.0;
    get_double(d, m[2], PTR_KEY(p, ptr, "origin"), &f->origin);
    if (m[3] != NULL) {
        PTR_KEY(p, ptr, "range");
        if (!cJSON_IsArray(m[3]) || cJSON_GetArraySize(m[3]) != 2) {
            derr(d, MYO_E_INVALID, p, "expected an array of two angles [low, high], got %s",
                 cJSON_IsArray(m[3]) ? "another number of items" : type_name(m[3]));
        } else {
            ptr_index(q, sizeof q, p, 0);
            get_double(d, cJSON_GetArrayItem(m[3], 0), q, &f->range_lo);
            ptr_index(q, sizeof q, p, 1);
            get_double(d, cJSON_GetArrayItem(m[3], 1), q, &f->range_hi);
        }
    }
    if (m[0] == NULL)
        return;
    PTR_KEY(p, ptr, "coefficients_m");
    int n = cJSON_IsArray(m[0]) ? cJSON_GetArraySize(m[0]) : -1;
    if (n < 1 || n > MYO_ARM_COEF_MAX) {
        if (n < 0)
            derr(d, MYO_E_INVALID, p, "expected an array of numbers, got %s", type_name(m[0]));
        else
            derr(d, MYO_E_INVALID, p,
                 "must list 1 to %d coefficients (a polynomial of degree at most %d), got %d",
                 MYO_ARM_COEF_MAX, MYO_ARM_COEF_MAX - 1, n);
        return;
    }
    int j = 0;
    for (const cJSON *c = m[0]->child; c != NULL; c = c->next, j++) {
        ptr_index(q, sizeof q, p, j);
        need(d, c, q);
        get_double(d, c, q, &f->coef_m[j]);
    }
    f->n_coef = n;
}

static void decode_muscle(struct dec *d, const cJSON *item, const char *ptr, struct myo_muscle *mu)
{
    static const char *const keys[] = {
        "name",    "f0max_n",     "moment_arm_m",   "fibre_length_norm", "fibre_velocity_norm",
        "fatigue", "recruitment", "max_excitation", "stimulation"};
    const cJSON *m[COUNT(keys)];
    char p[MYO_ERROR_POINTER_MAX];
    myo_muscle_default(mu);
    if (!get_object(d, item, ptr, keys, COUNT(keys), m))
        return;
    need(d, m[0], PTR_KEY(p, ptr, "name"));
    const char *name = get_string(d, m[0], p);
    if (name != NULL) {
        size_t n = strlen(name);
        if (n >= MYO_NAME_MAX)
            derr(d, MYO_E_INVALID, p, "must be shorter than %d characters, got %zu bytes",
                 MYO_NAME_MAX, n);
        else
            memcpy(mu->name, name, n + 1);
    }
    need(d, m[1], PTR_KEY(p, ptr, "f0max_n"));
    get_double(d, m[1], p, &mu->f0max_n);
    need(d, m[2], PTR_KEY(p, ptr, "moment_arm_m"));
    decode_moment_arm(d, m[2], p, mu);
    get_double(d, m[3], PTR_KEY(p, ptr, "fibre_length_norm"), &mu->fibre_length);
    get_double(d, m[4], PTR_KEY(p, ptr, "fibre_velocity_norm"), &mu->fibre_velocity);
    if (m[5] != NULL)
        decode_fatigue(d, m[5], PTR_KEY(p, ptr, "fatigue"), &mu->fatigue);
    if (m[6] != NULL)
        decode_recruitment(d, m[6], PTR_KEY(p, ptr, "recruitment"), &mu->recruitment);
    get_double(d, m[7], PTR_KEY(p, ptr, "max_excitation"), &mu->max_excitation);
    if (m[8] != NULL) {
        int before = d->errors.count;
        decode_stimulation(d, m[8], PTR_KEY(p, ptr, "stimulation"), &mu->stimulation);
        if (d->errors.count != before)
            mu->stimulation.enabled = false; /* its validation would only repeat the errors */
    }
}

static void decode_muscles(struct dec *d, const cJSON *item, struct myo_problem *pb)
{
    if (!cJSON_IsArray(item)) {
        derr(d, MYO_E_INVALID, "/muscles", "expected an array, got %s", type_name(item));
        return;
    }
    int n = 0;
    for (const cJSON *c = item->child; c != NULL; c = c->next)
        n++;
    if (n > MYO_MUSCLES_MAX) {
        derr(d, MYO_E_LIMIT, "/muscles", "must list at most %d muscles, got %d", MYO_MUSCLES_MAX,
             n);
        return;
    }
    int i = 0;
    for (const cJSON *c = item->child; c != NULL; c = c->next, i++) {
        char p[MYO_ERROR_POINTER_MAX];
        ptr_index(p, sizeof p, "/muscles", i);
        decode_muscle(d, c, p, &pb->muscles[i]);
    }
    pb->n_muscles = n; /* 0 is reported by validation */
}

/* load.profile: {"phases": [{"duration_s", and "weight_n" or "fraction"}], "repeat"} */
static void decode_profile(struct dec *d, const cJSON *item, struct myo_profile *pr)
{
    static const char *const keys[] = {"phases", "repeat"};
    static const char *const phase_keys[] = {"duration_s", "weight_n", "fraction"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/load/profile", keys, COUNT(keys), m))
        return;
    if (m[1] != NULL) {
        if (cJSON_IsBool(m[1]))
            pr->repeat = cJSON_IsTrue(m[1]);
        else
            derr(d, MYO_E_INVALID, "/load/profile/repeat", "expected true or false, got %s",
                 type_name(m[1]));
    }
    need(d, m[0], "/load/profile/phases");
    if (m[0] == NULL)
        return;
    if (!cJSON_IsArray(m[0])) {
        derr(d, MYO_E_INVALID, "/load/profile/phases", "expected an array, got %s",
             type_name(m[0]));
        return;
    }
    int n = 0;
    for (const cJSON *c = m[0]->child; c != NULL; c = c->next)
        n++;
    if (n == 0) {
        derr(d, MYO_E_INVALID, "/load/profile/phases", "must list at least one phase");
        return;
    }
    if (n > MYO_PHASES_MAX) {
        derr(d, MYO_E_LIMIT, "/load/profile/phases", "must list at most %d phases, got %d",
             MYO_PHASES_MAX, n);
        return;
    }
    int j = 0;
    for (const cJSON *c = m[0]->child; c != NULL; c = c->next, j++) {
        char p[MYO_ERROR_POINTER_MAX], q[MYO_ERROR_POINTER_MAX + 16];
        ptr_index(p, sizeof p, "/load/profile/phases", j);
        const cJSON *f[COUNT(phase_keys)];
        struct myo_phase *ph = &pr->phases[j];
        if (!get_object(d, c, p, phase_keys, COUNT(phase_keys), f))
            continue;
        need(d, f[0], PTR_KEY(q, p, "duration_s"));
        get_double(d, f[0], PTR_KEY(q, p, "duration_s"), &ph->duration_s);
        if (f[1] != NULL && f[2] != NULL) {
            derr(d, MYO_E_INVALID, PTR_KEY(q, p, "fraction"),
                 "give either weight_n or fraction (of load.weight_n), not both");
        } else if (f[1] == NULL && f[2] == NULL) {
            derr(d, MYO_E_INVALID, PTR_KEY(q, p, "weight_n"),
                 "is required (or fraction, of load.weight_n; 0 is a rest)");
        } else if (f[2] != NULL) {
            ph->by_fraction = true;
            get_double(d, f[2], PTR_KEY(q, p, "fraction"), &ph->fraction);
        } else {
            get_double(d, f[1], PTR_KEY(q, p, "weight_n"), &ph->weight_n);
        }
    }
    pr->n_phases = n;
}

static void decode_load(struct dec *d, const cJSON *item, bool have_preset, struct myo_load *l,
                        struct myo_profile *pr)
{
    static const char *const keys[] = {"weight_n", "com_distance_m", "inertia_kgm2",
                                       "elbow_angle_deg", "profile"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/load", keys, COUNT(keys), m))
        return;
    if (!have_preset) {
        need(d, m[0], "/load/weight_n");
        need(d, m[1], "/load/com_distance_m");
    }
    get_double(d, m[0], "/load/weight_n", &l->weight_n);
    get_double(d, m[1], "/load/com_distance_m", &l->com_distance_m);
    get_double(d, m[2], "/load/inertia_kgm2", &l->inertia_kgm2);
    get_double(d, m[3], "/load/elbow_angle_deg", &l->elbow_angle_deg);
    if (m[4] != NULL)
        decode_profile(d, m[4], pr);
}

static void decode_objective(struct dec *d, const cJSON *item, struct myo_objective *o)
{
    static const char *const keys[] = {"kind", "exponent", "regularization"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/objective", keys, COUNT(keys), m))
        return;
    need(d, m[0], "/objective/kind");
    int kind = (int)o->kind;
    get_enum(d, m[0], "/objective/kind", objective_names, COUNT(objective_names), &kind);
    o->kind = (enum myo_objective_kind)kind;
    get_int(d, m[1], "/objective/exponent", &o->exponent);
    get_double(d, m[2], "/objective/regularization", &o->regularization);
}

static void decode_discretization(struct dec *d, const cJSON *item, struct myo_discretization *z)
{
    static const char *const keys[] = {"method", "intervals", "order", "omega0_rad_s"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/discretization", keys, COUNT(keys), m))
        return;
    int method = -1;
    get_enum(d, m[0], "/discretization/method", method_names, COUNT(method_names), &method);
    if (method >= 0)
        z->method = (enum myo_method)method;
    get_int(d, m[1], "/discretization/intervals", &z->intervals);
    bool fourier = method == MYO_METHOD_FOURIER;
    bool known = m[0] == NULL || method >= 0; /* an unknown method is reported already */
    if (known && !fourier) {
        if (m[2] != NULL)
            derr(d, MYO_E_INVALID, "/discretization/order",
                 "is only allowed with method \"fourier\"");
        if (m[3] != NULL)
            derr(d, MYO_E_INVALID, "/discretization/omega0_rad_s",
                 "is only allowed with method \"fourier\"");
    } else {
        get_int(d, m[2], "/discretization/order", &z->order);
        get_double(d, m[3], "/discretization/omega0_rad_s", &z->omega0_rad_s);
    }
}

/* The last value of the number array member key of a result's muscle. */
static bool last_of(const cJSON *muscle, const char *key, double *out)
{
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(muscle, key);
    int n = cJSON_IsArray(a) ? cJSON_GetArraySize(a) : 0;
    const cJSON *x = n > 0 ? cJSON_GetArrayItem(a, n - 1) : NULL;
    if (!cJSON_IsNumber(x) || !isfinite(x->valuedouble))
        return false;
    *out = x->valuedouble;
    return true;
}

/* initial_state {"kind": "after_job", "job": ID}: the final state of the caller's own job,
 * as kind "given" (the result's numbers are printed to round-trip: the state is exact). */
static void decode_after_job(struct dec *d, const cJSON *job, const struct myo_problem *pb,
                             struct myo_initial_state *s)
{
    const char *ptr = "/initial_state/job";
    need(d, job, ptr);
    const char *id = get_string(d, job, ptr);
    if (id == NULL)
        return;
    if (d->jobs == NULL) {
        derr(d, MYO_E_UNSUPPORTED, "/initial_state/kind",
             "\"after_job\" names a job of the service (POST /v1/jobs); here give kind \"given\" "
             "with the state (Ma, Mr, Mf)");
        return;
    }
    size_t len = 0;
    enum myo_codec_job_lookup why = MYO_CODEC_JOB_UNKNOWN;
    char *text = d->jobs->result(d->jobs->user, id, &len, &why);
    if (text == NULL) {
        derr(d, MYO_E_INVALID, ptr, "%s",
             why == MYO_CODEC_JOB_UNFINISHED  ? "the job has not finished: its final state is not "
                                                "known yet"
             : why == MYO_CODEC_JOB_NO_RESULT ? "the job finished without a result (no final "
                                                "state)"
                                              : "no such job (of yours)");
        return;
    }
    cJSON *root = cJSON_ParseWithLengthOpts(text, len, NULL, 0);
    free(text);
    const cJSON *ms = cJSON_GetObjectItemCaseSensitive(root, "muscles");
    int n = cJSON_IsArray(ms) ? cJSON_GetArraySize(ms) : -1;
    bool same = n == pb->n_muscles;
    for (int i = 0; same && i < n; i++) {
        const cJSON *m = cJSON_GetArrayItem(ms, i);
        const cJSON *name = cJSON_GetObjectItemCaseSensitive(m, "name");
        same = cJSON_IsString(name) && strcmp(name->valuestring, pb->muscles[i].name) == 0;
        same = same && last_of(m, "active", &s->ma[i]) && last_of(m, "resting", &s->mr[i]) &&
               last_of(m, "fatigued", &s->mf[i]);
    }
    cJSON_Delete(root);
    if (!same) {
        derr(d, MYO_E_INVALID, ptr,
             "the job's muscles (or its result) do not match this request's %d muscles, by name "
             "and order: its final state cannot start them",
             pb->n_muscles);
        return;
    }
    s->kind = MYO_INITIAL_GIVEN;
    s->n_given = n;
}

static void decode_initial(struct dec *d, const cJSON *item, const struct myo_problem *pb,
                           struct myo_initial_state *s)
{
    const cJSON *kind_item = cJSON_GetObjectItemCaseSensitive(item, "kind");
    if (cJSON_IsObject(item) && cJSON_IsString(kind_item) &&
        strcmp(kind_item->valuestring, "after_job") == 0) {
        static const char *const keys[] = {"kind", "job", "ramp_s"};
        const cJSON *m[COUNT(keys)];
        if (!get_object(d, item, "/initial_state", keys, COUNT(keys), m))
            return;
        get_double(d, m[2], "/initial_state/ramp_s", &s->ramp_s);
        decode_after_job(d, m[1], pb, s);
        return;
    }
    static const char *const keys[] = {"kind", "ramp_s", "Ma", "Mr", "Mf"};
    static const char *const fractions[3] = {"/initial_state/Ma", "/initial_state/Mr",
                                             "/initial_state/Mf"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/initial_state", keys, COUNT(keys), m))
        return;
    int kind = -1;
    get_enum(d, m[0], "/initial_state/kind", initial_names, COUNT(initial_names), &kind);
    if (kind >= 0)
        s->kind = (enum myo_initial_kind)kind;
    bool known = m[0] == NULL || kind >= 0;
    if (known && kind != MYO_INITIAL_REST && kind != MYO_INITIAL_GIVEN) {
        if (m[1] != NULL)
            derr(d, MYO_E_INVALID, "/initial_state/ramp_s",
                 "is only allowed with kind \"rest\" or \"given\"");
    } else {
        get_double(d, m[1], "/initial_state/ramp_s", &s->ramp_s);
    }
    if (known && kind != MYO_INITIAL_GIVEN) {
        for (int q = 0; q < 3; q++)
            if (m[2 + q] != NULL)
                derr(d, MYO_E_INVALID, fractions[q], "is only allowed with kind \"given\"");
        return;
    }
    /* kind "given": three arrays, one fraction per muscle in the order of the muscles */
    double *dst[3] = {s->ma, s->mr, s->mf};
    bool bad = false;
    int count[3] = {0, 0, 0};
    for (int q = 0; q < 3; q++) {
        const cJSON *a = m[2 + q];
        need(d, a, fractions[q]);
        if (a == NULL)
            continue;
        if (!cJSON_IsArray(a)) {
            derr(d, MYO_E_INVALID, fractions[q],
                 "expected an array of numbers (one per muscle), got %s", type_name(a));
            bad = true;
            continue;
        }
        for (const cJSON *c = a->child; c != NULL; c = c->next, count[q]++) {
            char p[MYO_ERROR_POINTER_MAX];
            if (count[q] >= MYO_MUSCLES_MAX) {
                derr(d, MYO_E_LIMIT, fractions[q], "must list at most %d values (one per muscle)",
                     MYO_MUSCLES_MAX);
                bad = true;
                break;
            }
            ptr_index(p, sizeof p, fractions[q], count[q]);
            int before = d->errors.count;
            get_double(d, c, p, &dst[q][count[q]]);
            bad = bad || d->errors.count > before;
        }
    }
    s->n_given = count[0];
    for (int q = 1; q < 3 && !bad; q++) {
        if (m[2 + q] != NULL && m[2] != NULL && count[q] != count[0]) {
            derr(d, MYO_E_INVALID, fractions[q], "must have as many values as Ma (%d), got %d",
                 count[0], count[q]);
            bad = true;
        }
    }
    /* validation would only repeat these (a sum, a count) about values it never saw */
    if (bad || m[2] == NULL || m[3] == NULL || m[4] == NULL)
        for (int q = 0; q < 3 && d->n_suppress < COUNT(d->suppress); q++)
            d->suppress[d->n_suppress++] = fractions[q];
}

static void decode_output(struct dec *d, const cJSON *item, struct myo_output_settings *o)
{
    static const char *const keys[] = {"sample_interval_s", "stimulation_rate_hz"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/output", keys, COUNT(keys), m))
        return;
    get_double(d, m[0], "/output/sample_interval_s", &o->sample_interval_s);
    get_double(d, m[1], "/output/stimulation_rate_hz", &o->stimulation_rate_hz);
}

static void decode_solver(struct dec *d, const cJSON *item, struct myo_solver_settings *s)
{
    static const char *const keys[] = {"tolerance", "max_iterations", "time_limit_s", "moment_band",
                                       "linear_solver"};
    const cJSON *m[COUNT(keys)];
    if (!get_object(d, item, "/solver", keys, COUNT(keys), m))
        return;
    get_double(d, m[0], "/solver/tolerance", &s->tolerance);
    get_int(d, m[1], "/solver/max_iterations", &s->max_iterations);
    get_double(d, m[2], "/solver/time_limit_s", &s->time_limit_s);
    get_double(d, m[3], "/solver/moment_band", &s->moment_band);
    int solver = (int)s->linear_solver;
    get_enum(d, m[4], "/solver/linear_solver", linear_solver_names, COUNT(linear_solver_names),
             &solver);
    s->linear_solver = (enum myo_linear_solver)solver;
}

static void decode_root(struct dec *d, const cJSON *root, struct myo_problem *pb)
{
    static const char *const keys[] = {"muscles",       "preset",    "load",
                                       "objective",     "horizon_s", "discretization",
                                       "initial_state", "output",    "solver"};
    enum {
        K_MUSCLES,
        K_PRESET,
        K_LOAD,
        K_OBJECTIVE,
        K_HORIZON,
        K_DISC,
        K_INITIAL,
        K_OUTPUT,
        K_SOLVER
    };
    const cJSON *m[COUNT(keys)];
    if (!cJSON_IsObject(root)) {
        derr(d, MYO_E_INVALID, "", "expected an object (the request), got %s", type_name(root));
        return;
    }
    get_object(d, root, "", keys, COUNT(keys), m);

    bool have_preset = false;
    if (m[K_PRESET] != NULL && m[K_MUSCLES] != NULL) {
        derr(d, MYO_E_INVALID, "/preset", "give either muscles or a preset, not both");
    } else if (m[K_PRESET] != NULL) {
        const char *name = get_string(d, m[K_PRESET], "/preset");
        const struct myo_preset *preset = myo_preset_find(name);
        if (name != NULL && preset == NULL) {
            char avail[MYO_ERROR_MESSAGE_MAX] = "";
            size_t n = 0;
            for (int i = 0; i < myo_preset_count() && n < sizeof avail; i++)
                n += (size_t)snprintf(avail + n, sizeof avail - n, "%s\"%s\"", i ? ", " : "",
                                      myo_preset_get(i)->name);
            derr(d, MYO_E_INVALID, "/preset", "unknown preset; available: %s", avail);
        } else if (preset != NULL) {
            myo_preset_apply(preset, pb);
            have_preset = true;
        }
        if (!have_preset)
            d->suppress[d->n_suppress++] = "/muscles"; /* "no muscles" would only repeat it */
    } else if (m[K_MUSCLES] == NULL) {
        derr(d, MYO_E_INVALID, "/muscles", "is required (or give a preset)");
    }
    if (m[K_MUSCLES] != NULL)
        decode_muscles(d, m[K_MUSCLES], pb);

    if (m[K_LOAD] != NULL)
        decode_load(d, m[K_LOAD], have_preset || m[K_PRESET] != NULL, &pb->load, &pb->profile);
    else if (m[K_PRESET] == NULL)
        derr(d, MYO_E_INVALID, "/load", "is required (or give a preset)");

    need(d, m[K_OBJECTIVE], "/objective");
    if (m[K_OBJECTIVE] != NULL)
        decode_objective(d, m[K_OBJECTIVE], &pb->objective);
    need(d, m[K_HORIZON], "/horizon_s");
    get_double(d, m[K_HORIZON], "/horizon_s", &pb->horizon_s);
    if (m[K_DISC] != NULL)
        decode_discretization(d, m[K_DISC], &pb->discretization);
    if (m[K_INITIAL] != NULL)
        decode_initial(d, m[K_INITIAL], pb, &pb->initial_state);
    if (m[K_OUTPUT] != NULL)
        decode_output(d, m[K_OUTPUT], &pb->output);
    if (m[K_SOLVER] != NULL)
        decode_solver(d, m[K_SOLVER], &pb->solver);
}

/* Does pointer q name p or an ancestor of p? */
static bool covers(const char *q, const char *p)
{
    size_t n = strlen(q);
    return strncmp(p, q, n) == 0 && (p[n] == '\0' || p[n] == '/');
}

static bool is_suppressed(const struct dec *d, const char *p)
{
    for (int i = 0; i < d->errors.count; i++)
        if (covers(d->errors.items[i].pointer, p))
            return true;
    for (int i = 0; i < d->n_suppress; i++)
        if (covers(d->suppress[i], p))
            return true;
    return false;
}

static void publish_errors(const struct myo_error_list *from, struct myo_error_list *to)
{
    if (to != NULL)
        memcpy(to, from, sizeof *to);
}

enum myo_status myo_codec_decode_request(const char *json, size_t len,
                                         const struct myo_limits *limits,
                                         struct myo_problem *problem, struct myo_error_list *errors)
{
    return myo_codec_decode_request_jobs(json, len, limits, NULL, problem, errors);
}

enum myo_status myo_codec_decode_request_jobs(const char *json, size_t len,
                                              const struct myo_limits *limits,
                                              const struct myo_codec_jobs *jobs,
                                              struct myo_problem *problem,
                                              struct myo_error_list *errors)
{
    struct dec d;
    memset(&d, 0, sizeof d);
    d.jobs = jobs;
    struct scan sc = {(const unsigned char *)json, len, 0, NULL, 0};
    if (json == NULL || !scan_document(&sc)) {
        derr(&d, MYO_E_PARSE, "", "not well-formed JSON at byte offset %zu: %s", sc.pos,
             json == NULL ? "no input" : sc.why);
        publish_errors(&d.errors, errors);
        return MYO_E_PARSE;
    }
    if (sc.values > MYO_CODEC_VALUES_MAX) {
        /* refused before cJSON builds a tree: about 80 bytes a value, so a 1 MiB "[0,0,...]"
         * would take 40 MB (issue #18) */
        derr(&d, MYO_E_LIMIT, "",
             "the document has %zu JSON values; a request has at most %d (64 muscles with every "
             "field)",
             sc.values, MYO_CODEC_VALUES_MAX);
        publish_errors(&d.errors, errors);
        return MYO_E_LIMIT;
    }
    /* the BOM is skipped here: cJSON 1.7.15 skips it only when more than one byte follows */
    size_t start = len >= 3 && memcmp(json, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(json + start, len - start, &end, 0);
    if (root == NULL) {
        /* the scan accepted the text, which cJSON parses, so only memory can be missing */
        derr(&d, MYO_E_NOMEM, "", "out of memory while parsing the request");
        publish_errors(&d.errors, errors);
        return MYO_E_NOMEM;
    }
    struct myo_problem pb;
    myo_problem_default(&pb);
    decode_root(&d, root, &pb);
    cJSON_Delete(root);

    if (!is_suppressed(&d, "")) {
        struct myo_error_list v;
        memset(&v, 0, sizeof v);
        myo_problem_validate(&pb, limits, &v);
        struct myo_error_list merged = d.errors;
        for (int i = 0; i < v.count; i++)
            if (!is_suppressed(&d, v.items[i].pointer))
                myo_error_list_add(&merged, v.items[i].code, v.items[i].pointer, "%s",
                                   v.items[i].message);
        if (v.truncated)
            merged.truncated = 1;
        d.errors = merged;
    }
    publish_errors(&d.errors, errors);
    if (d.errors.count > 0)
        return d.errors.items[0].code;
    /* an arm given as a function of the angle: its value at the request's angle (validated) */
    myo_problem_resolve_arms(&pb);
    memcpy(problem, &pb, sizeof pb);
    return MYO_OK;
}

/* ================================ 4. the writer ================================ */

#define JW_DEPTH 8

struct jw {
    char *buf;
    size_t len, cap;
    bool oom;
    bool bad;                        /* a non-finite number was met; bad_ptr names it */
    int depth;                       /* open containers */
    int count[JW_DEPTH];             /* values written in each open container */
    size_t plen[JW_DEPTH];           /* length of ptr when the container was opened */
    char ptr[MYO_ERROR_POINTER_MAX]; /* path of the value being written */
    char bad_ptr[MYO_ERROR_POINTER_MAX];
};

static void jw_init(struct jw *w, size_t cap)
{
    memset(w, 0, sizeof *w);
    w->cap = cap < 256 ? 256 : cap;
    w->buf = malloc(w->cap);
    if (w->buf == NULL)
        w->oom = true;
}

bool myo_codec_reserve_(char **buf, size_t len, size_t *cap, size_t more, size_t min_cap)
{
    if (len + more < *cap)
        return true;
    size_t c = *cap < min_cap ? min_cap : *cap;
    while (len + more >= c) {
        if (c > SIZE_MAX / 2)
            return false;
        c *= 2;
    }
    char *b = realloc(*buf, c);
    if (b == NULL)
        return false;
    *buf = b;
    *cap = c;
    return true;
}

static bool jw_reserve(struct jw *w, size_t more)
{
    if (w->oom)
        return false;
    w->oom = !myo_codec_reserve_(&w->buf, w->len, &w->cap, more, 1);
    return !w->oom;
}

static void jw_raw(struct jw *w, const char *s, size_t n)
{
    if (!jw_reserve(w, n))
        return;
    memcpy(w->buf + w->len, s, n);
    w->len += n;
}

static void jw_char(struct jw *w, char c)
{
    if (!jw_reserve(w, 1))
        return;
    w->buf[w->len++] = c;
}

/* A JSON string: escapes what must be, replaces invalid UTF-8 by U+FFFD; reads at most max
 * bytes of s (fixed-size arrays need not be terminated). */
static void jw_quoted(struct jw *w, const char *s, size_t max)
{
    static const char hex[] = "0123456789abcdef";
    const unsigned char *p = (const unsigned char *)s;
    size_t n = strnlen(s, max);
    jw_char(w, '"');
    for (size_t i = 0; i < n;) {
        unsigned char c = p[i];
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            jw_raw(w, e, 2);
            i++;
        } else if (c < 0x20) {
            char e[6] = {'\\', 'u', '0', '0', hex[c >> 4], hex[c & 15]};
            if (c == '\n')
                jw_raw(w, "\\n", 2);
            else if (c == '\t')
                jw_raw(w, "\\t", 2);
            else if (c == '\r')
                jw_raw(w, "\\r", 2);
            else
                jw_raw(w, e, 6);
            i++;
        } else {
            size_t k = utf8_len(p + i, n - i);
            if (k == 0) {
                jw_raw(w, "\\ufffd", 6);
                i++;
            } else {
                jw_raw(w, (const char *)p + i, k);
                i += k;
            }
        }
    }
    jw_char(w, '"');
}

/* Separator and key before a value; key is NULL inside arrays. Sets ptr to the value's path
 * (the container's path plus the key or the index). */
static void jw_prefix(struct jw *w, const char *key)
{
    size_t base = w->depth > 0 ? w->plen[w->depth - 1] : 0;
    int idx = w->depth > 0 ? w->count[w->depth - 1]++ : 0;
    if (idx > 0)
        jw_char(w, ',');
    w->ptr[base] = '\0';
    if (w->depth == 0)
        return;
    if (key != NULL) {
        jw_quoted(w, key, SIZE_MAX);
        jw_char(w, ':');
        ptr_key(w->ptr + base, sizeof w->ptr - base, "", key);
    } else {
        ptr_index(w->ptr + base, sizeof w->ptr - base, "", idx);
    }
}

static void jw_open(struct jw *w, const char *key, char bracket)
{
    jw_prefix(w, key);
    jw_char(w, bracket);
    if (w->depth >= JW_DEPTH) {
        w->oom = true; /* programming error; never with the fixed shapes below */
        return;
    }
    w->plen[w->depth] = strlen(w->ptr);
    w->count[w->depth] = 0;
    w->depth++;
}

static void jw_close(struct jw *w, char bracket)
{
    jw_char(w, bracket);
    if (w->depth > 0)
        w->depth--;
}

#define jw_object(w, key) jw_open(w, key, '{')
#define jw_end_object(w) jw_close(w, '}')
#define jw_array(w, key) jw_open(w, key, '[')
#define jw_end_array(w) jw_close(w, ']')

static void jw_number(struct jw *w, const char *key, double v)
{
    char b[32];
    jw_prefix(w, key);
    if (!isfinite(v)) {
        if (!w->bad)
            memcpy(w->bad_ptr, w->ptr, sizeof w->ptr);
        w->bad = true;
        return;
    }
    int n = fmt_double(b, v);
    jw_raw(w, b, (size_t)n);
}

static void jw_int(struct jw *w, const char *key, long long v)
{
    char b[24];
    jw_prefix(w, key);
    int n = snprintf(b, sizeof b, "%lld", v);
    jw_raw(w, b, (size_t)n);
}

static void jw_string(struct jw *w, const char *key, const char *s, size_t max)
{
    jw_prefix(w, key);
    jw_quoted(w, s, max);
}

static void jw_bool(struct jw *w, const char *key, bool v)
{
    jw_prefix(w, key);
    jw_raw(w, v ? "true" : "false", v ? 4 : 5);
}

static void jw_null(struct jw *w, const char *key)
{
    jw_prefix(w, key);
    jw_raw(w, "null", 4);
}

/* An array of n doubles; the pointer of the first non-finite one is kept. */
static void jw_numbers(struct jw *w, const char *key, const double *v, int n)
{
    jw_array(w, key);
    for (int i = 0; i < n && !w->bad && !w->oom; i++) {
        if (i > 0)
            jw_char(w, ',');
        if (!isfinite(v[i])) {
            snprintf(w->bad_ptr, sizeof w->bad_ptr, "%.*s/%d", (int)w->plen[w->depth - 1], w->ptr,
                     i);
            w->bad = true;
            break;
        }
        char b[32];
        int k = fmt_double(b, v[i]);
        jw_raw(w, b, (size_t)k);
    }
    jw_end_array(w);
}

/* Ends the document: the NUL-terminated text, or NULL with err set. */
static char *jw_finish(struct jw *w, struct myo_error *err)
{
    jw_char(w, '\0');
    if (w->bad) {
        myo_error_set(err, MYO_E_NUMERIC, w->bad_ptr, "a non-finite number cannot be encoded");
        free(w->buf);
        return NULL;
    }
    if (w->oom) {
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory while encoding JSON");
        free(w->buf);
        return NULL;
    }
    myo_error_clear(err);
    return w->buf;
}

/* ================================ 5. encoders ================================ */

/* A channel's name, or its number (as the request gave it). */
static void write_channel(struct jw *w, const char *channel, bool is_number)
{
    if (is_number) {
        jw_number(w, "channel", strtod(channel, NULL));
    } else {
        jw_string(w, "channel", channel, MYO_NAME_MAX);
    }
}

static const char *stim_quantity_key(enum myo_stim_quantity q)
{
    return q == MYO_STIM_CURRENT ? "current_ma" : "pulse_width_us";
}

static void write_stimulation(struct jw *w, const struct myo_stimulation *st)
{
    jw_object(w, "stimulation");
    write_channel(w, st->channel, st->channel_is_number);
    jw_number(w, "frequency_hz", st->frequency_hz);
    jw_object(w, stim_quantity_key(st->quantity));
    jw_number(w, "threshold", st->threshold);
    jw_number(w, "saturation", st->saturation);
    jw_end_object(w);
    jw_end_object(w);
}

static void write_muscle(struct jw *w, const struct myo_muscle *m)
{
    jw_object(w, NULL);
    jw_string(w, "name", m->name, MYO_NAME_MAX);
    jw_number(w, "f0max_n", m->f0max_n);
    if (m->arm.n_coef > 0) {
        const struct myo_moment_arm_fn *f = &m->arm;
        jw_object(w, "moment_arm_m");
        jw_numbers(w, "coefficients_m", f->coef_m, f->n_coef);
        jw_string(w, "angle_unit", f->radians ? "rad" : "deg", SIZE_MAX);
        jw_number(w, "origin", f->origin);
        double range[2] = {f->range_lo, f->range_hi};
        jw_numbers(w, "range", range, 2);
        jw_end_object(w);
    } else {
        jw_number(w, "moment_arm_m", m->moment_arm_m);
    }
    jw_number(w, "fibre_length_norm", m->fibre_length);
    jw_number(w, "fibre_velocity_norm", m->fibre_velocity);
    jw_object(w, "fatigue");
    jw_number(w, "kf", m->fatigue.kf);
    jw_number(w, "kr", m->fatigue.kr);
    jw_number(w, "ld", m->fatigue.ld);
    jw_number(w, "lr", m->fatigue.lr);
    jw_end_object(w);
    jw_object(w, "recruitment");
    jw_string(w, "order", myo_recruitment_order_str(m->recruitment.order), SIZE_MAX);
    jw_number(w, "a", m->recruitment.a);
    jw_number(w, "b", m->recruitment.b);
    jw_end_object(w);
    jw_number(w, "max_excitation", m->max_excitation);
    if (m->stimulation.enabled)
        write_stimulation(w, &m->stimulation);
    jw_end_object(w);
}

static void write_profile(struct jw *w, const struct myo_profile *pr);

/* the load object; pr (load.profile, NULL for none) inside it */
static void write_load(struct jw *w, const struct myo_load *l, const struct myo_profile *pr)
{
    jw_object(w, "load");
    jw_number(w, "weight_n", l->weight_n);
    jw_number(w, "com_distance_m", l->com_distance_m);
    jw_number(w, "inertia_kgm2", l->inertia_kgm2);
    jw_number(w, "elbow_angle_deg", l->elbow_angle_deg);
    if (pr != NULL)
        write_profile(w, pr);
    jw_end_object(w);
}

/* load.profile: written only when it has phases */
static void write_profile(struct jw *w, const struct myo_profile *pr)
{
    int n = pr->n_phases > MYO_PHASES_MAX ? MYO_PHASES_MAX : pr->n_phases;
    if (n > 0) {
        jw_object(w, "profile");
        jw_array(w, "phases");
        for (int j = 0; j < n; j++) {
            const struct myo_phase *ph = &pr->phases[j];
            jw_object(w, NULL);
            jw_number(w, "duration_s", ph->duration_s);
            if (ph->by_fraction)
                jw_number(w, "fraction", ph->fraction);
            else
                jw_number(w, "weight_n", ph->weight_n);
            jw_end_object(w);
        }
        jw_end_array(w);
        jw_bool(w, "repeat", pr->repeat);
        jw_end_object(w);
    }
}

/* The canonical request: every member written, in SPEC order, except those the decoder refuses
 * in that context (order and omega0_rad_s without method fourier, ramp_s without kind rest or
 * given, the given fractions without kind given)
 * and derivative_check and sequence_min_intervals, which are not part of the request. So
 * decode(encode(p)) == p for every decoded p (test_codec, fuzz_request). */
char *myo_codec_encode_request(const struct myo_problem *problem, struct myo_error *err)
{
    struct jw w;
    const struct myo_problem *p = problem;
    int n = p->n_muscles < 0 ? 0 : p->n_muscles > MYO_MUSCLES_MAX ? MYO_MUSCLES_MAX : p->n_muscles;
    jw_init(&w, 1024 + 400 * (size_t)n);
    jw_object(&w, NULL);
    jw_array(&w, "muscles");
    for (int i = 0; i < n; i++)
        write_muscle(&w, &p->muscles[i]);
    jw_end_array(&w);
    write_load(&w, &p->load, &p->profile);
    jw_object(&w, "objective");
    jw_string(&w, "kind", myo_objective_kind_str(p->objective.kind), SIZE_MAX);
    jw_int(&w, "exponent", p->objective.exponent);
    jw_number(&w, "regularization", p->objective.regularization);
    jw_end_object(&w);
    jw_number(&w, "horizon_s", p->horizon_s);
    jw_object(&w, "discretization");
    jw_string(&w, "method", myo_method_str(p->discretization.method), SIZE_MAX);
    jw_int(&w, "intervals", p->discretization.intervals);
    if (p->discretization.method == MYO_METHOD_FOURIER) {
        jw_int(&w, "order", p->discretization.order);
        jw_number(&w, "omega0_rad_s", p->discretization.omega0_rad_s);
    }
    jw_end_object(&w);
    jw_object(&w, "initial_state");
    const struct myo_initial_state *ist = &p->initial_state;
    jw_string(&w, "kind", myo_initial_kind_str(ist->kind), SIZE_MAX);
    if (ist->kind == MYO_INITIAL_REST || ist->kind == MYO_INITIAL_GIVEN)
        jw_number(&w, "ramp_s", ist->ramp_s);
    if (ist->kind == MYO_INITIAL_GIVEN) {
        int ng = ist->n_given < 0                 ? 0
                 : ist->n_given > MYO_MUSCLES_MAX ? MYO_MUSCLES_MAX
                                                  : ist->n_given;
        jw_numbers(&w, "Ma", ist->ma, ng);
        jw_numbers(&w, "Mr", ist->mr, ng);
        jw_numbers(&w, "Mf", ist->mf, ng);
    }
    jw_end_object(&w);
    jw_object(&w, "output");
    jw_number(&w, "sample_interval_s", p->output.sample_interval_s);
    jw_number(&w, "stimulation_rate_hz", p->output.stimulation_rate_hz);
    jw_end_object(&w);
    jw_object(&w, "solver");
    jw_number(&w, "tolerance", p->solver.tolerance);
    jw_int(&w, "max_iterations", p->solver.max_iterations);
    jw_number(&w, "time_limit_s", p->solver.time_limit_s);
    jw_number(&w, "moment_band", p->solver.moment_band);
    jw_string(&w, "linear_solver", myo_linear_solver_str(p->solver.linear_solver), SIZE_MAX);
    jw_end_object(&w);
    jw_end_object(&w);
    return jw_finish(&w, err);
}

/* "stimulation" (absent without channels): {"rate_hz", "time_s", "channels": [{"channel",
 * "muscle", "frequency_hz", "quantity", "unit", "excitation", "value"}], "delivered":
 * {"max_relative_moment_error", "moment_error_threshold", "settle_s", "passed", "message"}}. */
static void write_stimulation_set(struct jw *w, const struct myo_result *r)
{
    const struct myo_stimulation_set *set = &r->stimulation;
    if (set->n_channels <= 0)
        return; /* absent: a result without channels is the one of SPEC §3 */
    int ns = set->n_samples;
    jw_object(w, "stimulation");
    jw_number(w, "rate_hz", set->rate_hz);
    jw_numbers(w, "time_s", set->time_s, ns);
    jw_array(w, "channels");
    for (int c = 0; c < set->n_channels && c < MYO_MUSCLES_MAX; c++) {
        const struct myo_channel_schedule *ch = &set->channels[c];
        bool pw = ch->quantity != MYO_STIM_CURRENT;
        jw_object(w, NULL);
        write_channel(w, ch->channel, ch->channel_is_number);
        int mi = ch->muscle >= 0 && ch->muscle < r->n_muscles ? ch->muscle : 0;
        jw_string(w, "muscle", r->muscles[mi].name, MYO_NAME_MAX);
        jw_number(w, "frequency_hz", ch->frequency_hz);
        jw_string(w, "quantity", pw ? "pulse_width" : "current", SIZE_MAX);
        jw_string(w, "unit", pw ? "us" : "mA", SIZE_MAX);
        jw_numbers(w, "excitation", ch->excitation, ns);
        jw_numbers(w, "value", ch->value, ns);
        jw_end_object(w);
    }
    jw_end_array(w);
    const struct myo_schedule_check *d = &set->delivered;
    jw_object(w, "delivered");
    jw_number(w, "max_relative_moment_error", d->max_relative_moment_error);
    jw_number(w, "moment_error_threshold", d->moment_error_threshold);
    jw_number(w, "settle_s", d->settle_s);
    jw_bool(w, "passed", d->passed);
    jw_string(w, "message", d->message, sizeof d->message);
    jw_end_object(w);
    jw_end_object(w);
}

char *myo_codec_encode_result(const struct myo_result *result, struct myo_error *err)
{
    const struct myo_result *r = result;
    int ns = r->n_samples, nm = r->n_muscles;
    if (ns < 0 || nm < 0 || nm > MYO_MUSCLES_MAX) {
        myo_error_set(err, MYO_E_INTERNAL, "", "result has %d samples and %d muscles", ns, nm);
        return NULL;
    }
    if (ns > 0) {
        bool missing = r->time_s == NULL || r->moment_residual_nm == NULL;
        for (int i = 0; i < nm; i++) {
            const struct myo_muscle_series *s = &r->muscles[i];
            missing = missing || s->excitation == NULL || s->active == NULL || s->resting == NULL ||
                      s->fatigued == NULL || s->activation == NULL || s->force_n == NULL;
        }
        const struct myo_stimulation_set *set = &r->stimulation;
        missing = missing || set->n_channels < 0 || set->n_channels > MYO_MUSCLES_MAX ||
                  (set->n_channels > 0 && (set->n_samples < 0 || set->time_s == NULL));
        for (int c = 0; !missing && c < set->n_channels; c++)
            missing = set->channels[c].excitation == NULL || set->channels[c].value == NULL;
        if (missing) {
            myo_error_set(err, MYO_E_INTERNAL, "", "result has %d samples but an array is NULL",
                          ns);
            return NULL;
        }
    }
    struct jw w;
    /* ~20 bytes per number: preallocating avoids most of the doubling copies */
    jw_init(&w, 4096 + (size_t)ns * (size_t)(2 + 6 * nm) * 20);
    jw_object(&w, NULL);

    const struct myo_solver_report *s = &r->solver;
    jw_object(&w, "solver");
    jw_string(&w, "status", myo_outcome_str(s->status), SIZE_MAX);
    jw_string(&w, "message", s->message, sizeof s->message);
    jw_int(&w, "iterations", s->iterations);
    jw_number(&w, "objective", s->objective);
    jw_number(&w, "wall_time_s", s->wall_time_s);
    jw_number(&w, "eval_time_s", s->eval_time_s);
    jw_number(&w, "constraint_violation", s->constraint_violation);
    if (s->method != NULL)
        jw_string(&w, "method", s->method, SIZE_MAX);
    else
        jw_null(&w, "method");
    jw_int(&w, "intervals", s->intervals);
    jw_int(&w, "refinements", s->refinements);
    jw_int(&w, "variables", s->variables);
    jw_int(&w, "constraints", s->constraints);
    jw_string(&w, "linear_solver", s->linear_solver != NULL ? s->linear_solver : "none", SIZE_MAX);
    jw_end_object(&w);

    jw_numbers(&w, "time_s", r->time_s, ns);
    jw_array(&w, "muscles");
    for (int i = 0; i < nm; i++) {
        const struct myo_muscle_series *m = &r->muscles[i];
        jw_object(&w, NULL);
        jw_string(&w, "name", m->name, sizeof m->name);
        jw_numbers(&w, "excitation", m->excitation, ns);
        jw_numbers(&w, "active", m->active, ns);
        jw_numbers(&w, "resting", m->resting, ns);
        jw_numbers(&w, "fatigued", m->fatigued, ns);
        jw_numbers(&w, "activation", m->activation, ns);
        jw_numbers(&w, "force_n", m->force_n, ns);
        jw_end_object(&w);
    }
    jw_end_array(&w);
    jw_numbers(&w, "moment_residual_nm", r->moment_residual_nm, ns);
    jw_number(&w, "demand_nm", r->demand_nm);

    jw_object(&w, "indices");
    jw_int(&w, "exponent", r->exponent);
    jw_number(&w, "fatigue_s", r->indices.fatigue_s);
    jw_number(&w, "activation_s", r->indices.activation_s);
    jw_array(&w, "per_muscle");
    for (int i = 0; i < nm; i++) {
        const struct myo_muscle_series *m = &r->muscles[i];
        jw_object(&w, NULL);
        jw_string(&w, "name", m->name, sizeof m->name);
        jw_number(&w, "fatigue_s", m->indices.fatigue_s);
        jw_number(&w, "activation_s", m->indices.activation_s);
        jw_end_object(&w);
    }
    jw_end_array(&w);
    jw_end_object(&w);

    if (r->endurance_reached)
        jw_number(&w, "endurance_s", r->endurance_s);
    else
        jw_null(&w, "endurance_s");
    if (r->static_endurance_reached)
        jw_number(&w, "static_endurance_s", r->static_endurance_s);
    else
        jw_null(&w, "static_endurance_s");

    write_stimulation_set(&w, r);

    const struct myo_verification *v = &r->verification;
    jw_object(&w, "verification");
    jw_number(&w, "max_state_error", v->max_state_error);
    jw_number(&w, "max_moment_residual_nm", v->max_moment_residual_nm);
    jw_number(&w, "max_relative_moment_error", v->max_relative_moment_error);
    jw_number(&w, "moment_error_threshold", v->moment_error_threshold);
    jw_number(&w, "state_error_threshold", v->state_error_threshold);
    jw_number(&w, "settle_s", v->settle_s);
    jw_number(&w, "max_partition_error", v->max_partition_error);
    jw_number(&w, "max_excitation_excess", v->max_excitation_excess);
    jw_int(&w, "steps", v->steps);
    jw_int(&w, "regime_switches", v->regime_switches);
    jw_bool(&w, "passed", v->passed);
    jw_string(&w, "message", v->message, sizeof v->message);
    jw_end_object(&w);

    jw_end_object(&w);
    return jw_finish(&w, err);
}

char *myo_codec_encode_progress(const struct myo_progress *progress, struct myo_error *err)
{
    struct jw w;
    jw_init(&w, 256);
    jw_object(&w, NULL);
    jw_int(&w, "iteration", progress->iteration);
    jw_int(&w, "pass", progress->pass);
    jw_number(&w, "objective", progress->objective);
    jw_number(&w, "inf_pr", progress->inf_pr);
    jw_number(&w, "inf_du", progress->inf_du);
    jw_number(&w, "elapsed_s", progress->elapsed_s);
    jw_end_object(&w);
    return jw_finish(&w, err);
}

/* The problem type URN of an error code (RFC 9457 §3.1.1); about:blank when nothing more
 * specific than the HTTP status can be said. */
static const char *problem_type(int http_status, const struct myo_error_list *errors)
{
    if (errors == NULL || errors->count == 0)
        return "about:blank";
    switch (errors->items[0].code) {
    case MYO_E_PARSE:
        return "urn:myoshare:problem:parse";
    case MYO_E_INVALID:
        return "urn:myoshare:problem:validation";
    case MYO_E_LIMIT:
        return "urn:myoshare:problem:limit";
    case MYO_E_UNSUPPORTED:
        return "urn:myoshare:problem:unsupported";
    default:
        return http_status >= 500 ? "urn:myoshare:problem:internal" : "about:blank";
    }
}

static const char *code_name(enum myo_status code)
{
    switch (code) {
    case MYO_OK:
        return "ok";
    case MYO_E_INVALID:
        return "invalid";
    case MYO_E_PARSE:
        return "parse";
    case MYO_E_LIMIT:
        return "limit";
    case MYO_E_UNSUPPORTED:
        return "unsupported";
    case MYO_E_NOMEM:
        return "nomem";
    case MYO_E_SOLVER:
        return "solver";
    case MYO_E_NUMERIC:
        return "numeric";
    case MYO_E_INTERNAL:
        return "internal";
    }
    return "internal";
}

char *myo_codec_encode_problem(int http_status, const char *title, const char *detail,
                               const struct myo_error_list *errors)
{
    struct jw w;
    jw_init(&w, 1024);
    jw_object(&w, NULL);
    jw_string(&w, "type", problem_type(http_status, errors), SIZE_MAX);
    if (title != NULL)
        jw_string(&w, "title", title, SIZE_MAX);
    jw_int(&w, "status", http_status);
    if (detail != NULL)
        jw_string(&w, "detail", detail, SIZE_MAX);
    if (errors != NULL && errors->count > 0) {
        int n = errors->count < MYO_ERROR_LIST_MAX ? errors->count : MYO_ERROR_LIST_MAX;
        jw_array(&w, "errors");
        for (int i = 0; i < n; i++) {
            const struct myo_error *e = &errors->items[i];
            jw_object(&w, NULL);
            jw_string(&w, "pointer", e->pointer, sizeof e->pointer);
            jw_string(&w, "message", e->message, sizeof e->message);
            jw_string(&w, "code", code_name(e->code), SIZE_MAX);
            jw_end_object(&w);
        }
        jw_end_array(&w);
        if (errors->truncated)
            jw_bool(&w, "errors_truncated", true);
    }
    jw_end_object(&w);
    return jw_finish(&w, NULL);
}

char *myo_codec_encode_string(const char *s, size_t max)
{
    struct jw w;
    jw_init(&w, 64);
    jw_quoted(&w, s != NULL ? s : "", max);
    return jw_finish(&w, NULL);
}

char *myo_codec_encode_presets(struct myo_error *err)
{
    struct jw w;
    jw_init(&w, 4096);
    jw_object(&w, NULL);
    jw_array(&w, "presets");
    for (int i = 0; i < myo_preset_count(); i++) {
        const struct myo_preset *p = myo_preset_get(i);
        jw_object(&w, NULL);
        jw_string(&w, "name", p->name, SIZE_MAX);
        jw_string(&w, "description", p->description, SIZE_MAX);
        jw_string(&w, "source", p->source, SIZE_MAX);
        jw_array(&w, "muscles");
        for (int k = 0; k < p->n_muscles; k++)
            write_muscle(&w, &p->muscles[k]);
        jw_end_array(&w);
        write_load(&w, &p->load, NULL);
        jw_end_object(&w);
    }
    jw_end_array(&w);
    jw_end_object(&w);
    return jw_finish(&w, err);
}
