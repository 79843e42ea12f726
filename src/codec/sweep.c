/* src/codec/sweep.c — sweep documents to variant requests, variant results to summary rows
 * (see myoshare/sweep.h).
 *
 * DESIGN: the second file of the codec with cJSON; it keeps no state between calls. Expansion
 * runs in four steps:
 *   1. the document is scanned as strictly as a request (codec.c's scan, codec_internal.h),
 *      then parsed by cJSON;
 *   2. its shape is checked (keys, pointer syntax, non-empty lists, the variant limit) before
 *      anything is built, so a sweep of a million grid points costs nothing to refuse;
 *   3. each variant is built on a copy of the base tree (pointers set in the order of
 *      sweep.h), printed compact with codec.c's number text, and decoded by
 *      myo_codec_decode_request_jobs(), the very call a single request goes through; its errors
 *      are mapped to the place in the sweep document that caused them (sweep.h);
 *   4. the caller's sweep is filled only when every variant decoded; otherwise every string is
 *      freed and the errors are published.
 * The tree is deleted before returning. Rows and summaries are text built here (the row from a
 * result's JSON, so that a service that stored results as text builds the same rows); numbers
 * go through the same shortest round-trip writer as the result, so a row's number has the text
 * it has in the result.
 */
#include "myoshare/sweep.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "codec_internal.h"

#define POINTER_TOKENS_MAX 32

/* ================================ text buffer ================================ */

struct sb {
    char *buf;
    size_t len, cap;
    bool oom;
};

static bool sb_reserve(struct sb *b, size_t more)
{
    if (b->oom)
        return false;
    b->oom = !myo_codec_reserve_(&b->buf, b->len, &b->cap, more, 256);
    return !b->oom;
}

static void sb_raw(struct sb *b, const char *s, size_t n)
{
    if (!sb_reserve(b, n))
        return;
    memcpy(b->buf + b->len, s, n);
    b->len += n;
    b->buf[b->len] = '\0';
}

static void sb_str(struct sb *b, const char *s)
{
    sb_raw(b, s, strlen(s));
}

static void sb_printf(struct sb *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void sb_printf(struct sb *b, const char *fmt, ...)
{
    char tmp[128];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n > 0)
        sb_raw(b, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
}

/* The buffer's text (never NULL unless out of memory), handed to the caller. */
static char *sb_take(struct sb *b)
{
    if (b->oom) {
        free(b->buf);
        return NULL;
    }
    if (b->buf == NULL && sb_reserve(b, 1))
        b->buf[0] = '\0';
    return b->buf;
}

static void sb_number(struct sb *b, double x)
{
    char t[32];
    if (!isfinite(x)) {
        /* out of a double's range in the document: written so that the request's decoder
         * reports it at its field ("the value overflows a double") */
        sb_str(b, x < 0 ? "-1e999" : "1e999");
        return;
    }
    int n = myo_codec_format_double_(t, x);
    sb_raw(b, t, (size_t)n);
}

/* A JSON string of s, valid UTF-8 already (scanned, or a key of ours). */
static void sb_quoted(struct sb *b, const char *s)
{
    static const char hex[] = "0123456789abcdef";
    sb_raw(b, "\"", 1);
    for (const char *p = s; *p != '\0'; p++) {
        unsigned char c = (unsigned char)*p;
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            sb_raw(b, e, 2);
        } else if (c < 0x20) {
            char e[6] = {'\\', 'u', '0', '0', hex[c >> 4], hex[c & 15]};
            sb_raw(b, e, 6);
        } else {
            sb_raw(b, p, 1);
        }
    }
    sb_raw(b, "\"", 1);
}

/* Compact JSON of a parsed value. */
static void sb_value(struct sb *b, const cJSON *v)
{
    if (cJSON_IsNumber(v)) {
        sb_number(b, v->valuedouble);
    } else if (cJSON_IsString(v)) {
        sb_quoted(b, v->valuestring);
    } else if (cJSON_IsTrue(v)) {
        sb_str(b, "true");
    } else if (cJSON_IsFalse(v)) {
        sb_str(b, "false");
    } else if (cJSON_IsArray(v) || cJSON_IsObject(v)) {
        bool obj = cJSON_IsObject(v);
        sb_raw(b, obj ? "{" : "[", 1);
        for (const cJSON *c = v->child; c != NULL; c = c->next) {
            if (c != v->child)
                sb_raw(b, ",", 1);
            if (obj) {
                sb_quoted(b, c->string);
                sb_raw(b, ":", 1);
            }
            sb_value(b, c);
        }
        sb_raw(b, obj ? "}" : "]", 1);
    } else {
        sb_str(b, "null");
    }
}

static char *value_text(const cJSON *v)
{
    struct sb b = {0};
    sb_value(&b, v);
    return sb_take(&b);
}

/* ================================ pointers ================================ */

/* Appends key escaped as one RFC 6901 token (~ -> ~0, / -> ~1). */
static void sb_token(struct sb *b, const char *key)
{
    for (const char *k = key; *k != '\0'; k++) {
        if (*k == '~')
            sb_raw(b, "~0", 2);
        else if (*k == '/')
            sb_raw(b, "~1", 2);
        else
            sb_raw(b, k, 1);
    }
}

/* Why pointer p (a key of grid or of a variant) cannot be a sweep pointer, or NULL. */
static const char *pointer_fault(const char *p)
{
    if (p[0] != '/')
        return "must be a JSON pointer into the base request, starting with '/' "
               "(e.g. \"/load/weight_n\")";
    if (strlen(p) > MYO_SWEEP_POINTER_MAX)
        return "is longer than 64 bytes";
    int tokens = 0;
    for (const char *c = p; *c != '\0'; c++) {
        if (*c == '/' && ++tokens > POINTER_TOKENS_MAX)
            return "has too many levels";
        if (*c == '~' && c[1] != '0' && c[1] != '1')
            return "has '~' not followed by 0 or 1 (RFC 6901: \"~0\" is '~', \"~1\" is '/')";
    }
    return NULL;
}

/* The next token of pointer *p (after its '/'), unescaped into tok; advances *p. */
static void next_token(const char **p, char tok[MYO_SWEEP_POINTER_MAX + 1])
{
    const char *c = *p + 1;
    size_t n = 0;
    while (*c != '\0' && *c != '/') {
        if (*c == '~') {
            tok[n++] = c[1] == '0' ? '~' : '/';
            c += 2;
        } else {
            tok[n++] = *c++;
        }
    }
    tok[n] = '\0';
    *p = c;
}

/* An array index token: digits without a leading zero; -1 otherwise. */
static long array_index(const char *tok)
{
    if (tok[0] == '\0' || (tok[0] == '0' && tok[1] != '\0'))
        return -1;
    long v = 0;
    for (const char *c = tok; *c != '\0'; c++) {
        if (*c < '0' || *c > '9' || v > 100000000)
            return -1;
        v = v * 10 + (*c - '0');
    }
    return v;
}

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
    return "null";
}

/* Fills why (MYO_ERROR_MESSAGE_MAX bytes), truncated to fit. */
static void say(char *why, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void say(char *why, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, MYO_ERROR_MESSAGE_MAX, fmt, ap);
    va_end(ap);
}

/* Sets pointer ptr (syntax checked) of root to a copy of value. Missing object members are
 * created (objects on the way); array elements must exist. *created tells that the last member
 * did not exist. Returns NULL, or why it cannot be set (why is a buffer of MYO_ERROR_MESSAGE_MAX
 * bytes) or "" when out of memory. */
static const char *set_pointer(cJSON *root, const char *ptr, const cJSON *value, bool *created,
                               char *why)
{
    char tok[MYO_SWEEP_POINTER_MAX + 1];
    const char *p = ptr;
    cJSON *cur = root;
    *created = false;
    for (;;) {
        int before = (int)(p - ptr); /* ptr[0, before) points at cur */
        next_token(&p, tok);
        bool last = *p == '\0';
        if (cJSON_IsObject(cur)) {
            cJSON *child = cJSON_GetObjectItemCaseSensitive(cur, tok);
            if (last) {
                cJSON *copy = cJSON_Duplicate(value, 1);
                if (copy == NULL)
                    return "";
                if (child != NULL) {
                    cJSON_ReplaceItemInObjectCaseSensitive(cur, tok, copy);
                } else if (!cJSON_AddItemToObject(cur, tok, copy)) {
                    cJSON_Delete(copy);
                    return "";
                } else {
                    *created = true;
                }
                return NULL;
            }
            if (child == NULL) {
                const char *q = p;
                char next[MYO_SWEEP_POINTER_MAX + 1];
                next_token(&q, next);
                if (array_index(next) >= 0) {
                    say(why,
                        "%.*s does not exist in the base, and only object members are created, "
                        "not the elements of an array",
                        (int)(p - ptr), ptr);
                    return why;
                }
                child = cJSON_AddObjectToObject(cur, tok);
                if (child == NULL)
                    return "";
            }
            cur = child;
        } else if (cJSON_IsArray(cur)) {
            long i = array_index(tok);
            int n = cJSON_GetArraySize(cur);
            if (i < 0 || i >= n) {
                say(why,
                    "%.*s is an array of %d element%s in the base: \"%s\" is not one of its "
                    "indices (only missing object members are created)",
                    before, ptr, n, n == 1 ? "" : "s", tok);
                return why;
            }
            if (last) {
                cJSON *copy = cJSON_Duplicate(value, 1);
                if (copy == NULL)
                    return "";
                cJSON_ReplaceItemInArray(cur, (int)i, copy);
                return NULL;
            }
            cur = cJSON_GetArrayItem(cur, (int)i);
        } else {
            say(why, "%.*s is %s in the base, not an object or an array: nothing can be set in it",
                before, ptr, type_name(cur));
            return why;
        }
    }
}

/* ================================ expansion ================================ */

struct axis {
    const char *pointer; /* the key, as written (RFC 6901 text) */
    const cJSON *values; /* grid: the array; variants: unused */
    int n;
};

struct exp {
    struct myo_error_list errors;
};

static void eadd(struct exp *e, enum myo_status code, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void eadd(struct exp *e, enum myo_status code, const char *pointer, const char *fmt, ...)
{
    /* the same place reported once (a bad grid value spoils every variant that uses it) */
    for (int i = 0; i < e->errors.count; i++)
        if (strcmp(e->errors.items[i].pointer, pointer) == 0)
            return;
    va_list ap;
    va_start(ap, fmt);
    myo_error_list_vadd(&e->errors, code, pointer, fmt, ap);
    va_end(ap);
}

/* "/grid/<key>" or "/variants/<i>/<key>" into out (a pointer buffer). */
static void key_location(char out[MYO_ERROR_POINTER_MAX], int variant_entry, const char *key)
{
    struct sb b = {0};
    if (variant_entry >= 0)
        sb_printf(&b, "/variants/%d/", variant_entry);
    else
        sb_str(&b, "/grid/");
    sb_token(&b, key);
    snprintf(out, MYO_ERROR_POINTER_MAX, "%s", b.buf != NULL && !b.oom ? b.buf : "");
    free(b.buf);
}

/* Checks the keys of a grid or of one entry of variants (obj, at location loc). */
static void check_keys(struct exp *e, const cJSON *obj, int variant_entry)
{
    int n = 0;
    for (const cJSON *c = obj->child; c != NULL; c = c->next)
        n++;
    if (n > MYO_SWEEP_AXES_MAX) {
        /* before the duplicate test, which compares every pair */
        char loc[MYO_ERROR_POINTER_MAX];
        if (variant_entry >= 0)
            snprintf(loc, sizeof loc, "/variants/%d", variant_entry);
        else
            snprintf(loc, sizeof loc, "/grid");
        eadd(e, MYO_E_LIMIT, loc, "sets %d pointers; at most %d", n, MYO_SWEEP_AXES_MAX);
        return;
    }
    for (const cJSON *c = obj->child; c != NULL; c = c->next) {
        char loc[MYO_ERROR_POINTER_MAX];
        key_location(loc, variant_entry, c->string);
        const char *fault = pointer_fault(c->string);
        if (fault != NULL)
            eadd(e, MYO_E_INVALID, loc, "%s", fault);
        for (const cJSON *d = obj->child; d != c; d = d->next)
            if (strcmp(d->string, c->string) == 0)
                eadd(e, MYO_E_INVALID, loc, "duplicate pointer (each may appear once)");
    }
}

/* JSON values in a tree (as the scan counts them). */
static size_t count_values(const cJSON *v)
{
    size_t n = 1;
    for (const cJSON *c = v->child; c != NULL; c = c->next)
        n += count_values(c);
    return n;
}

/* Is q the pointer p or an ancestor of it? */
static bool covers(const char *q, const char *p)
{
    size_t n = strlen(q);
    return strncmp(p, q, n) == 0 && (p[n] == '\0' || p[n] == '/');
}

/* What one variant sets: its entry's members, then one value per grid axis. */
struct setting {
    const char *pointer;
    const cJSON *value;
    int variant_entry; /* >= 0: a member of variants[variant_entry]; -1: a grid value */
    int grid_value;    /* the index in the grid axis's list */
    bool created;
};

/* Where in the sweep document the error at request field f of a variant comes from. */
static void blame(char out[MYO_ERROR_POINTER_MAX], const struct setting *s, int ns, const char *f,
                  const char *message)
{
    const struct setting *best = NULL;
    for (int i = 0; i < ns; i++)
        if (covers(s[i].pointer, f) &&
            (best == NULL || strlen(s[i].pointer) > strlen(best->pointer)))
            best = &s[i];
    struct sb b = {0};
    if (best == NULL) {
        sb_str(&b, "/base");
        sb_str(&b, f);
    } else {
        bool at_key = best->created && strcmp(best->pointer, f) == 0 &&
                      strncmp(message, "unknown key", 11) == 0;
        if (best->variant_entry >= 0)
            sb_printf(&b, "/variants/%d/", best->variant_entry);
        else
            sb_str(&b, "/grid/");
        sb_token(&b, best->pointer);
        if (best->variant_entry < 0 && !at_key)
            sb_printf(&b, "/%d", best->grid_value);
        sb_str(&b, f + strlen(best->pointer));
    }
    snprintf(out, MYO_ERROR_POINTER_MAX, "%s", b.buf != NULL && !b.oom ? b.buf : "");
    free(b.buf);
}

/* A base that names a preset, for a sweep with a pointer into /muscles: a copy with the
 * preset's muscles and load written out (the base's own load members over the preset's) and
 * no "preset", which decodes to the same problem and has muscles to set. NULL when the base
 * does not name a known preset (the decoder reports an unknown one) or out of memory. */
static cJSON *preset_written_out(const cJSON *base)
{
    const cJSON *name = cJSON_GetObjectItemCaseSensitive(base, "preset");
    const struct myo_preset *preset =
        cJSON_IsString(name) ? myo_preset_find(name->valuestring) : NULL;
    if (preset == NULL || cJSON_GetObjectItemCaseSensitive(base, "muscles") != NULL)
        return NULL;
    struct myo_problem *pb = malloc(sizeof *pb);
    if (pb == NULL)
        return NULL;
    myo_problem_default(pb);
    myo_preset_apply(preset, pb);
    char *text = myo_codec_encode_request(pb, NULL);
    free(pb);
    cJSON *canon = text != NULL ? cJSON_Parse(text) : NULL;
    free(text);
    cJSON *copy = cJSON_Duplicate(base, 1);
    cJSON *muscles = cJSON_DetachItemFromObjectCaseSensitive(canon, "muscles");
    cJSON *load = cJSON_DetachItemFromObjectCaseSensitive(canon, "load");
    cJSON_Delete(canon);
    const cJSON *given = cJSON_GetObjectItemCaseSensitive(base, "load");
    bool ok = copy != NULL && muscles != NULL && load != NULL;
    for (const cJSON *c = cJSON_IsObject(given) ? given->child : NULL; ok && c != NULL;
         c = c->next) {
        cJSON *v = cJSON_Duplicate(c, 1);
        ok = v != NULL;
        if (ok && cJSON_GetObjectItemCaseSensitive(load, c->string) != NULL)
            cJSON_ReplaceItemInObjectCaseSensitive(load, c->string, v);
        else if (ok)
            ok = cJSON_AddItemToObject(load, c->string, v);
    }
    if (!ok) {
        cJSON_Delete(copy);
        cJSON_Delete(muscles);
        cJSON_Delete(load);
        return NULL;
    }
    cJSON_DeleteItemFromObjectCaseSensitive(copy, "preset");
    cJSON_AddItemToObject(copy, "muscles", muscles);
    if (cJSON_IsObject(given) || given == NULL) {
        cJSON_DeleteItemFromObjectCaseSensitive(copy, "load");
        cJSON_AddItemToObject(copy, "load", load);
    } else {
        cJSON_Delete(load); /* not an object: left for the decoder to report */
    }
    return copy;
}

/* Does the sweep set anything in /muscles? */
static bool sets_muscles(const struct axis *axes, int n_axes, const cJSON *variants)
{
    for (int a = 0; a < n_axes; a++)
        if (covers("/muscles", axes[a].pointer))
            return true;
    for (const cJSON *v = variants != NULL ? variants->child : NULL; v != NULL; v = v->next)
        for (const cJSON *c = v->child; c != NULL; c = c->next)
            if (covers("/muscles", c->string))
                return true;
    return false;
}

void myo_sweep_settings_default(struct myo_sweep_settings *settings)
{
    settings->limits = NULL;
    settings->jobs = NULL;
    settings->max_variants = MYO_SWEEP_VARIANTS_DEFAULT;
}

void myo_sweep_deinit(struct myo_sweep *sweep)
{
    if (sweep == NULL)
        return;
    for (int i = 0; i < sweep->n_variants && sweep->variants != NULL; i++) {
        free(sweep->variants[i].request);
        free(sweep->variants[i].variant);
    }
    free(sweep->variants);
    sweep->variants = NULL;
    sweep->n_variants = 0;
}

/* Checks the document's shape (step 2); fills the grid axes and counts. */
static void check_shape(struct exp *e, const cJSON *root, const cJSON **base, const cJSON **grid,
                        const cJSON **variants, struct axis *axes, int *n_axes)
{
    static const char *const keys[] = {"base", "grid", "variants"};
    const cJSON *m[3] = {NULL, NULL, NULL};
    *n_axes = 0;
    if (!cJSON_IsObject(root)) {
        eadd(e, MYO_E_INVALID, "", "expected an object (the sweep), got %s", type_name(root));
        return;
    }
    for (const cJSON *c = root->child; c != NULL; c = c->next) {
        int k = 0;
        while (k < 3 && strcmp(keys[k], c->string) != 0)
            k++;
        struct sb b = {0};
        sb_str(&b, "/");
        sb_token(&b, c->string);
        char loc[MYO_ERROR_POINTER_MAX];
        snprintf(loc, sizeof loc, "%s", b.buf != NULL && !b.oom ? b.buf : "");
        free(b.buf);
        if (k == 3)
            eadd(e, MYO_E_INVALID, loc, "unknown key; allowed keys: base, grid, variants");
        else if (m[k] != NULL)
            eadd(e, MYO_E_INVALID, loc, "duplicate key (each key may appear once)");
        else
            m[k] = c;
    }
    *base = m[0];
    *grid = m[1];
    *variants = m[2];
    if (m[0] == NULL)
        eadd(e, MYO_E_INVALID, "/base", "is required (the request the variants are made from)");
    else if (!cJSON_IsObject(m[0]))
        eadd(e, MYO_E_INVALID, "/base", "expected an object (a request), got %s", type_name(m[0]));
    if (m[1] == NULL && m[2] == NULL)
        eadd(e, MYO_E_INVALID, "", "give grid or variants (or both): a sweep varies its base");
    if (m[1] != NULL) {
        if (!cJSON_IsObject(m[1]) || m[1]->child == NULL) {
            eadd(e, MYO_E_INVALID, "/grid",
                 "expected an object of at least one pointer, each with its list of values, "
                 "got %s",
                 cJSON_IsObject(m[1]) ? "an empty object" : type_name(m[1]));
        } else {
            check_keys(e, m[1], -1);
            for (const cJSON *c = m[1]->child; c != NULL && *n_axes < MYO_SWEEP_AXES_MAX;
                 c = c->next) {
                int n = cJSON_IsArray(c) ? cJSON_GetArraySize(c) : 0;
                if (n == 0) {
                    char loc[MYO_ERROR_POINTER_MAX];
                    key_location(loc, -1, c->string);
                    eadd(e, MYO_E_INVALID, loc, "expected a non-empty array of values, got %s",
                         cJSON_IsArray(c) ? "an empty array" : type_name(c));
                }
                axes[*n_axes].pointer = c->string;
                axes[*n_axes].values = c;
                axes[*n_axes].n = n;
                (*n_axes)++;
            }
        }
    }
    if (m[2] != NULL) {
        if (!cJSON_IsArray(m[2]) || m[2]->child == NULL) {
            eadd(e, MYO_E_INVALID, "/variants",
                 "expected a non-empty array of objects {POINTER: VALUE}, got %s",
                 cJSON_IsArray(m[2]) ? "an empty array" : type_name(m[2]));
            return;
        }
        int i = 0;
        for (const cJSON *v = m[2]->child; v != NULL; v = v->next, i++) {
            if (!cJSON_IsObject(v)) {
                char loc[MYO_ERROR_POINTER_MAX];
                snprintf(loc, sizeof loc, "/variants/%d", i);
                eadd(e, MYO_E_INVALID, loc, "expected an object {POINTER: VALUE, ...}, got %s",
                     type_name(v));
                continue;
            }
            check_keys(e, v, i);
            for (const cJSON *c = v->child; c != NULL; c = c->next)
                for (int a = 0; a < *n_axes; a++)
                    if (strcmp(axes[a].pointer, c->string) == 0) {
                        char loc[MYO_ERROR_POINTER_MAX];
                        key_location(loc, i, c->string);
                        eadd(e, MYO_E_INVALID, loc,
                             "is also an axis of grid: a pointer is set once per variant");
                    }
        }
    }
}

enum myo_status myo_sweep_expand(const char *json, size_t len,
                                 const struct myo_sweep_settings *settings, struct myo_sweep *sweep,
                                 struct myo_error_list *errors)
{
    struct myo_sweep_settings def;
    if (settings == NULL) {
        myo_sweep_settings_default(&def);
        settings = &def;
    }
    struct exp e;
    memset(&e, 0, sizeof e);
    struct myo_sweep out = {0, NULL};
    cJSON *root = NULL, *written_out = NULL;
    struct myo_problem *pb = NULL;
    enum myo_status st = MYO_OK;
    memset(sweep, 0, sizeof *sweep);

    int max = settings->max_variants;
    if (max < 1 || max > MYO_SWEEP_VARIANTS_CEILING) {
        myo_error_list_add(&e.errors, MYO_E_INTERNAL, "",
                           "max_variants %d is outside [1, %d] (the configuration is wrong)", max,
                           MYO_SWEEP_VARIANTS_CEILING);
        goto fail;
    }
    size_t values = 0, at = 0;
    const char *why = NULL;
    if (!myo_codec_scan_(json, len, &values, &at, &why)) {
        eadd(&e, MYO_E_PARSE, "", "not well-formed JSON at byte offset %zu: %s", at, why);
        goto fail;
    }
    if (values > MYO_SWEEP_VALUES_MAX) {
        eadd(&e, MYO_E_LIMIT, "", "the document has %zu JSON values; a sweep has at most %d",
             values, MYO_SWEEP_VALUES_MAX);
        goto fail;
    }
    size_t start = len >= 3 && memcmp(json, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
    root = cJSON_ParseWithLengthOpts(json + start, len - start, NULL, 0);
    if (root == NULL) {
        myo_error_list_add(&e.errors, MYO_E_NOMEM, "", "out of memory while parsing the sweep");
        goto fail;
    }

    const cJSON *base = NULL, *grid = NULL, *variants = NULL;
    struct axis axes[MYO_SWEEP_AXES_MAX];
    int n_axes = 0;
    check_shape(&e, root, &base, &grid, &variants, axes, &n_axes);
    if (e.errors.count > 0)
        goto fail;
    size_t base_values = count_values(base);
    if (base_values > MYO_CODEC_VALUES_MAX) {
        /* refused once, before it is copied for every variant */
        eadd(&e, MYO_E_LIMIT, "/base", "the base has %zu JSON values; a request has at most %d",
             base_values, MYO_CODEC_VALUES_MAX);
        goto fail;
    }

    int n_entries = variants != NULL ? cJSON_GetArraySize(variants) : 1;
    double points = 1; /* in double: a grid's product may overflow an int */
    for (int a = 0; a < n_axes; a++)
        points *= axes[a].n;
    if (n_entries > max || (double)n_entries * points > max) {
        const char *where = n_entries > max ? "/variants" : "/grid";
        char how[MYO_ERROR_MESSAGE_MAX] = "";
        size_t k = 0;
        if (variants != NULL)
            k += (size_t)snprintf(how, sizeof how, "%d variants", n_entries);
        for (int a = 0; a < n_axes && k < sizeof how; a++)
            k += (size_t)snprintf(how + k, sizeof how - k, "%s%d", k > 0 ? " x " : "", axes[a].n);
        eadd(&e, MYO_E_LIMIT, where, "the sweep has %.0f variants (%s); the limit is %d",
             (double)n_entries * points, how, max);
        goto fail;
    }
    int n_points = (int)points;
    int total = n_entries * n_points;

    out.variants = calloc((size_t)total, sizeof *out.variants);
    out.n_variants = out.variants != NULL ? total : 0;
    if (sets_muscles(axes, n_axes, variants)) {
        written_out = preset_written_out(base);
        if (written_out != NULL)
            base = written_out;
    }
    pb = malloc(sizeof *pb);
    if (out.variants == NULL || pb == NULL) {
        myo_error_list_add(&e.errors, MYO_E_NOMEM, "", "out of memory expanding the sweep");
        goto fail;
    }

    /* a full error list: the rest could only repeat or be dropped */
    for (int k = 0; k < total && e.errors.count < MYO_ERROR_LIST_MAX; k++) {
        int entry = k / n_points, point = k % n_points;
        const cJSON *ventry = variants != NULL ? cJSON_GetArrayItem(variants, entry) : NULL;
        struct setting set[2 * MYO_SWEEP_AXES_MAX];
        int ns = 0;
        if (ventry != NULL)
            for (const cJSON *c = ventry->child; c != NULL; c = c->next)
                set[ns++] = (struct setting){c->string, c, entry, 0, false};
        /* grid point -> one index per axis, last axis fastest */
        int rest = point;
        int idx[MYO_SWEEP_AXES_MAX];
        for (int a = n_axes - 1; a >= 0; a--) {
            idx[a] = rest % axes[a].n;
            rest /= axes[a].n;
        }
        for (int a = 0; a < n_axes; a++)
            set[ns++] = (struct setting){
                axes[a].pointer, cJSON_GetArrayItem(axes[a].values, idx[a]), -1, idx[a], false};

        cJSON *req = cJSON_Duplicate(base, 1);
        if (req == NULL) {
            myo_error_list_add(&e.errors, MYO_E_NOMEM, "", "out of memory expanding the sweep");
            goto fail;
        }
        bool bad = false;
        for (int i = 0; i < ns; i++) {
            char whybuf[MYO_ERROR_MESSAGE_MAX];
            const char *fault =
                set_pointer(req, set[i].pointer, set[i].value, &set[i].created, whybuf);
            if (fault != NULL && fault[0] == '\0') {
                cJSON_Delete(req);
                myo_error_list_add(&e.errors, MYO_E_NOMEM, "", "out of memory expanding the sweep");
                goto fail;
            }
            if (fault != NULL) {
                char loc[MYO_ERROR_POINTER_MAX];
                key_location(loc, set[i].variant_entry, set[i].pointer);
                eadd(&e, MYO_E_INVALID, loc, "variant %d: %s", k, fault);
                bad = true;
            }
        }
        if (bad) {
            cJSON_Delete(req);
            continue;
        }
        struct sb text = {0}, desc = {0};
        sb_value(&text, req);
        cJSON_Delete(req);
        sb_raw(&desc, "{", 1);
        for (int i = 0; i < ns; i++) {
            if (i > 0)
                sb_raw(&desc, ",", 1);
            sb_quoted(&desc, set[i].pointer);
            sb_raw(&desc, ":", 1);
            sb_value(&desc, set[i].value);
        }
        sb_raw(&desc, "}", 1);
        if (text.oom || desc.oom) {
            free(text.buf);
            free(desc.buf);
            myo_error_list_add(&e.errors, MYO_E_NOMEM, "", "out of memory expanding the sweep");
            goto fail;
        }
        struct myo_error_list v;
        st = myo_codec_decode_request_jobs(text.buf, text.len, settings->limits, settings->jobs, pb,
                                           &v);
        if (st < 0) {
            free(text.buf);
            free(desc.buf);
            myo_error_list_add(&e.errors, st, "", "variant %d: %s", k,
                               v.count > 0 ? v.items[0].message : myo_status_str(st));
            goto fail;
        }
        for (int i = 0; i < v.count; i++) {
            char loc[MYO_ERROR_POINTER_MAX];
            blame(loc, set, ns, v.items[i].pointer, v.items[i].message);
            eadd(&e, v.items[i].code, loc, "variant %d: %s: %s", k,
                 v.items[i].pointer[0] != '\0' ? v.items[i].pointer : "(the request)",
                 v.items[i].message);
        }
        if (v.truncated)
            e.errors.truncated = 1;
        out.variants[k].request = text.buf;
        out.variants[k].request_len = text.len;
        out.variants[k].variant = desc.buf;
        out.variants[k].variants_index = variants != NULL ? entry : -1;
        out.variants[k].grid_index = n_axes > 0 ? point : -1;
        int last = n_axes - 1;
        out.variants[k].neighbour =
            n_axes > 0 && idx[last] > 0 &&
                    cJSON_IsNumber(cJSON_GetArrayItem(axes[last].values, idx[last])) &&
                    cJSON_IsNumber(cJSON_GetArrayItem(axes[last].values, idx[last] - 1))
                ? k - 1
                : -1;
    }
    if (e.errors.count > 0)
        goto fail;
    cJSON_Delete(written_out);
    cJSON_Delete(root);
    free(pb);
    *sweep = out;
    if (errors != NULL)
        memcpy(errors, &e.errors, sizeof *errors);
    return MYO_OK;

fail:
    cJSON_Delete(written_out);
    cJSON_Delete(root);
    free(pb);
    myo_sweep_deinit(&out);
    if (errors != NULL)
        memcpy(errors, &e.errors, sizeof *errors);
    return e.errors.count > 0 ? e.errors.items[0].code : MYO_E_INTERNAL;
}

/* ================================ rows and summaries ================================ */

/* The member at a path of names (NULL-terminated), or NULL. */
static const cJSON *at_path(const cJSON *root, const char *const *names)
{
    const cJSON *c = root;
    for (int i = 0; names[i] != NULL && c != NULL; i++)
        c = cJSON_GetObjectItemCaseSensitive(c, names[i]);
    return c;
}

char *myo_sweep_encode_row(int index, const char *variant, const char *result_json, size_t len,
                           struct myo_error *err)
{
    static const char *const p_status[] = {"solver", "status", NULL};
    static const char *const p_message[] = {"solver", "message", NULL};
    static const char *const p_iter[] = {"solver", "iterations", NULL};
    static const char *const p_exp[] = {"indices", "exponent", NULL};
    static const char *const p_fat[] = {"indices", "fatigue_s", NULL};
    static const char *const p_act[] = {"indices", "activation_s", NULL};
    static const char *const p_obj[] = {"solver", "objective", NULL};
    static const char *const p_end[] = {"endurance_s", NULL};
    static const char *const p_send[] = {"static_endurance_s", NULL};
    static const char *const p_res[] = {"verification", "max_moment_residual_nm", NULL};
    static const char *const p_rel[] = {"verification", "max_relative_moment_error", NULL};
    static const char *const p_pass[] = {"verification", "passed", NULL};
    static const char *const p_wall[] = {"solver", "wall_time_s", NULL};
    /* row members in order; the kind each must have: s string, n number, N number or null,
     * b boolean */
    static const struct {
        const char *key;
        const char *const *path;
        char kind;
    } fields[] = {{"status", p_status, 's'},
                  {"message", p_message, 's'},
                  {"iterations", p_iter, 'n'},
                  {"exponent", p_exp, 'n'},
                  {"fatigue_s", p_fat, 'n'},
                  {"activation_s", p_act, 'n'},
                  {"objective_value", p_obj, 'n'},
                  {"endurance_s", p_end, 'N'},
                  {"static_endurance_s", p_send, 'N'},
                  {"max_moment_residual_nm", p_res, 'n'},
                  {"max_relative_moment_error", p_rel, 'n'},
                  {"passed", p_pass, 'b'},
                  {"wall_time_s", p_wall, 'n'}};
    cJSON *root = result_json != NULL ? cJSON_ParseWithLengthOpts(result_json, len, NULL, 0) : NULL;
    if (root == NULL) {
        myo_error_set(err, MYO_E_INVALID, "", "the result is not JSON");
        return NULL;
    }
    struct sb b = {0};
    sb_printf(&b, "{\"index\":%d,\"variant\":", index);
    sb_str(&b, variant != NULL ? variant : "{}");
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        const cJSON *v = at_path(root, fields[i].path);
        char kind = fields[i].kind;
        bool ok = (kind == 's' && cJSON_IsString(v)) || (kind == 'b' && cJSON_IsBool(v)) ||
                  ((kind == 'n' || kind == 'N') && cJSON_IsNumber(v)) ||
                  (kind == 'N' && cJSON_IsNull(v));
        if (!ok) {
            myo_error_set(err, MYO_E_INVALID, "", "the result has no valid %s (%s)", fields[i].key,
                          v == NULL ? "missing" : type_name(v));
            cJSON_Delete(root);
            free(b.buf);
            return NULL;
        }
        if (strcmp(fields[i].key, "exponent") == 0)
            sb_str(&b, ",\"indices\":{");
        else if (strcmp(fields[i].key, "objective_value") == 0)
            sb_str(&b, "},");
        else
            sb_str(&b, ",");
        sb_quoted(&b, fields[i].key);
        sb_raw(&b, ":", 1);
        sb_value(&b, v);
    }
    sb_str(&b, "}");
    cJSON_Delete(root);
    char *row = sb_take(&b);
    if (row == NULL)
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory encoding a row");
    return row;
}

char *myo_sweep_encode_failed_row(int index, const char *variant, const char *status,
                                  const char *message, double wall_time_s)
{
    char *qs = myo_codec_encode_string(status != NULL ? status : "error", SIZE_MAX);
    char *qm = myo_codec_encode_string(message != NULL ? message : "", SIZE_MAX);
    struct sb b = {0};
    if (qs == NULL || qm == NULL) {
        free(qs);
        free(qm);
        return NULL;
    }
    sb_printf(&b, "{\"index\":%d,\"variant\":", index);
    sb_str(&b, variant != NULL ? variant : "{}");
    sb_str(&b, ",\"status\":");
    sb_str(&b, qs);
    sb_str(&b, ",\"message\":");
    sb_str(&b, qm);
    sb_str(&b, ",\"iterations\":null,\"indices\":null,\"objective_value\":null,"
               "\"endurance_s\":null,\"static_endurance_s\":null,"
               "\"max_moment_residual_nm\":null,\"max_relative_moment_error\":null,"
               "\"passed\":null,\"wall_time_s\":");
    sb_number(&b, isfinite(wall_time_s) && wall_time_s >= 0 ? wall_time_s : 0);
    sb_str(&b, "}");
    free(qs);
    free(qm);
    return sb_take(&b);
}

char *myo_sweep_encode_summary(int n, char *const *rows)
{
    struct sb b = {0};
    sb_printf(&b, "{\"variants\":%d,\"rows\":[", n);
    for (int i = 0; i < n; i++) {
        if (i > 0)
            sb_raw(&b, ",", 1);
        sb_str(&b, rows[i] != NULL ? rows[i] : "null");
    }
    sb_str(&b, "]}");
    return sb_take(&b);
}

/* One CSV cell: quoted when it holds a comma, a quote or a line end (RFC 4180). */
static void csv_cell(struct sb *b, const char *s)
{
    if (strpbrk(s, ",\"\r\n") == NULL) {
        sb_str(b, s);
        return;
    }
    sb_raw(b, "\"", 1);
    for (const char *c = s; *c != '\0'; c++) {
        if (*c == '"')
            sb_raw(b, "\"", 1);
        sb_raw(b, c, 1);
    }
    sb_raw(b, "\"", 1);
}

/* A value as a cell: strings as they are, null empty, the rest as JSON. */
static void csv_value(struct sb *b, const cJSON *v)
{
    if (v == NULL || cJSON_IsNull(v))
        return;
    if (cJSON_IsString(v)) {
        csv_cell(b, v->valuestring);
        return;
    }
    char *t = value_text(v);
    if (t == NULL) {
        b->oom = true;
        return;
    }
    csv_cell(b, t);
    free(t);
}

char *myo_sweep_summary_csv(const char *summary_json, size_t len, struct myo_error *err)
{
    static const struct {
        const char *head;
        const char *key;
        const char *sub; /* member of indices, or NULL */
    } cols[] = {{"status", "status", NULL},
                {"iterations", "iterations", NULL},
                {"fatigue_s [s]", "indices", "fatigue_s"},
                {"activation_s [s]", "indices", "activation_s"},
                {"objective_value", "objective_value", NULL},
                {"endurance_s [s]", "endurance_s", NULL},
                {"static_endurance_s [s]", "static_endurance_s", NULL},
                {"max_moment_residual_nm [N m]", "max_moment_residual_nm", NULL},
                {"max_relative_moment_error [1]", "max_relative_moment_error", NULL},
                {"passed", "passed", NULL},
                {"wall_time_s [s]", "wall_time_s", NULL},
                {"message", "message", NULL}};
    cJSON *root =
        summary_json != NULL ? cJSON_ParseWithLengthOpts(summary_json, len, NULL, 0) : NULL;
    const cJSON *rows = cJSON_GetObjectItemCaseSensitive(root, "rows");
    if (!cJSON_IsArray(rows)) {
        cJSON_Delete(root);
        myo_error_set(err, MYO_E_INVALID, "", "not a sweep summary (no rows)");
        return NULL;
    }
    /* the variants' pointers, in order of first appearance */
    const char **ptrs = NULL;
    int np = 0, cap = 0;
    struct sb b = {0};
    for (const cJSON *r = rows->child; r != NULL; r = r->next) {
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(r, "variant");
        for (const cJSON *c = cJSON_IsObject(v) ? v->child : NULL; c != NULL; c = c->next) {
            int i = 0;
            while (i < np && strcmp(ptrs[i], c->string) != 0)
                i++;
            if (i < np)
                continue;
            if (np == cap) {
                int ncap = cap == 0 ? 8 : 2 * cap;
                const char **n = realloc(ptrs, (size_t)ncap * sizeof *n);
                if (n == NULL) {
                    b.oom = true;
                    goto done;
                }
                ptrs = n;
                cap = ncap;
            }
            ptrs[np++] = c->string;
        }
    }
    /* the service's rows name their child job (myo_sweep_row_with_job): a column after index */
    bool jobs = false;
    for (const cJSON *r = rows->child; r != NULL && !jobs; r = r->next)
        jobs = cJSON_IsString(cJSON_GetObjectItemCaseSensitive(r, "job"));
    sb_str(&b, jobs ? "index,job" : "index");
    for (int i = 0; i < np; i++) {
        sb_raw(&b, ",", 1);
        csv_cell(&b, ptrs[i]);
    }
    for (size_t k = 0; k < sizeof cols / sizeof cols[0]; k++) {
        sb_raw(&b, ",", 1);
        sb_str(&b, cols[k].head);
    }
    sb_raw(&b, "\n", 1);
    for (const cJSON *r = rows->child; r != NULL; r = r->next) {
        csv_value(&b, cJSON_GetObjectItemCaseSensitive(r, "index"));
        if (jobs) {
            sb_raw(&b, ",", 1);
            csv_value(&b, cJSON_GetObjectItemCaseSensitive(r, "job"));
        }
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(r, "variant");
        for (int i = 0; i < np; i++) {
            sb_raw(&b, ",", 1);
            csv_value(&b, cJSON_GetObjectItemCaseSensitive(v, ptrs[i]));
        }
        for (size_t k = 0; k < sizeof cols / sizeof cols[0]; k++) {
            const cJSON *c = cJSON_GetObjectItemCaseSensitive(r, cols[k].key);
            if (cols[k].sub != NULL)
                c = cJSON_GetObjectItemCaseSensitive(c, cols[k].sub);
            sb_raw(&b, ",", 1);
            csv_value(&b, c);
        }
        sb_raw(&b, "\n", 1);
    }
done:
    free(ptrs);
    cJSON_Delete(root);
    char *csv = sb_take(&b);
    if (csv == NULL)
        myo_error_set(err, MYO_E_NOMEM, "", "out of memory writing the CSV");
    return csv;
}
