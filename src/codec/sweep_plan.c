/* src/codec/sweep_plan.c — a sweep as the service stores it: its variants' canonical requests
 * (see myoshare/sweep.h, "The service's plan").
 *
 * DESIGN: no state between calls. myo_sweep_plan() runs myo_sweep_expand() (every variant
 * validated, errors pointing into the sweep document), then decodes each variant's request
 * once more and encodes it in canonical form, exactly as POST /v1/jobs does with a single
 * request, so that a variant's child job has the very request text that variant sent alone
 * would have. The plan keeps each variant's texts as JSON strings, not as nested values, so
 * that reading it back gives them byte for byte (a cJSON print could change a number's text,
 * and an idempotent resubmission compares requests byte for byte).
 */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "codec_internal.h"
#include "myoshare/sweep.h"

static const char plan_prefix[] = "{\"sweep\":[";

bool myo_sweep_plan_is(const char *text, size_t len)
{
    size_t n = sizeof plan_prefix - 1;
    return text != NULL && len >= n && memcmp(text, plan_prefix, n) == 0;
}

struct buf {
    char *s;
    size_t len, cap;
    bool oom;
};

static void put(struct buf *b, const char *s, size_t n)
{
    if (b->oom || !myo_codec_reserve_(&b->s, b->len, &b->cap, n, 4096)) {
        b->oom = true;
        return;
    }
    memcpy(b->s + b->len, s, n);
    b->len += n;
    b->s[b->len] = '\0';
}

static void put_string(struct buf *b, const char *s)
{
    char *q = myo_codec_encode_string(s, SIZE_MAX);
    if (q == NULL) {
        b->oom = true;
        return;
    }
    put(b, q, strlen(q));
    free(q);
}

enum myo_status myo_sweep_plan(const char *json, size_t len,
                               const struct myo_sweep_settings *settings, double max_time_limit_s,
                               char **plan, size_t *plan_len, double *time_limit_s,
                               struct myo_error_list *errors)
{
    *plan = NULL;
    *plan_len = 0;
    *time_limit_s = 0;
    struct myo_sweep sw;
    enum myo_status st = myo_sweep_expand(json, len, settings, &sw, errors);
    if (st != MYO_OK)
        return st;
    struct myo_problem *pb = malloc(sizeof *pb);
    struct buf b = {0};
    double longest = 0;
    if (pb == NULL) {
        st = MYO_E_NOMEM;
        goto fail;
    }
    put(&b, plan_prefix, sizeof plan_prefix - 1);
    for (int k = 0; k < sw.n_variants && !b.oom; k++) {
        const struct myo_sweep_variant *v = &sw.variants[k];
        st = myo_codec_decode_request_jobs(v->request, v->request_len,
                                           settings != NULL ? settings->limits : NULL,
                                           settings != NULL ? settings->jobs : NULL, pb, errors);
        if (st != MYO_OK)
            goto fail; /* expand decoded it already: only a lookup that changed meanwhile */
        if (pb->solver.time_limit_s > max_time_limit_s)
            pb->solver.time_limit_s = max_time_limit_s;
        struct myo_error err;
        char *canon = myo_codec_encode_request(pb, &err);
        if (canon == NULL) {
            st = err.code < 0 ? err.code : MYO_E_INTERNAL;
            myo_error_list_add(errors, st, "", "variant %d: %s", k, err.message);
            goto fail;
        }
        if (pb->solver.time_limit_s > longest)
            longest = pb->solver.time_limit_s;
        char t[32];
        myo_codec_format_double_(t, pb->solver.time_limit_s);
        put(&b, k > 0 ? ",{\"variant\":" : "{\"variant\":", k > 0 ? 12 : 11);
        put_string(&b, v->variant);
        put(&b, ",\"time_limit_s\":", 16);
        put(&b, t, strlen(t));
        put(&b, ",\"request\":", 11);
        put_string(&b, canon);
        put(&b, "}", 1);
        free(canon);
    }
    put(&b, "]}", 2);
    if (b.oom) {
        st = MYO_E_NOMEM;
        goto fail;
    }
    free(pb);
    myo_sweep_deinit(&sw);
    *plan = b.s;
    *plan_len = b.len;
    *time_limit_s = longest;
    return MYO_OK;
fail:
    if (st == MYO_E_NOMEM)
        myo_error_list_add(errors, MYO_E_NOMEM, "", "out of memory building the sweep");
    free(b.s);
    free(pb);
    myo_sweep_deinit(&sw);
    return st;
}

static char *dup_string(const cJSON *v)
{
    if (!cJSON_IsString(v))
        return NULL;
    return strdup(v->valuestring);
}

enum myo_status myo_sweep_plan_decode(const char *text, size_t len, struct myo_sweep_plan *out)
{
    memset(out, 0, sizeof *out);
    if (!myo_sweep_plan_is(text, len))
        return MYO_E_INVALID;
    cJSON *root = cJSON_ParseWithLengthOpts(text, len, NULL, 0);
    const cJSON *list = cJSON_GetObjectItemCaseSensitive(root, "sweep");
    int n = cJSON_IsArray(list) ? cJSON_GetArraySize(list) : 0;
    enum myo_status st = MYO_OK;
    if (root == NULL || n < 1) {
        cJSON_Delete(root);
        return root == NULL ? MYO_E_NOMEM : MYO_E_INVALID;
    }
    out->items = calloc((size_t)n, sizeof *out->items);
    if (out->items == NULL) {
        cJSON_Delete(root);
        return MYO_E_NOMEM;
    }
    out->n = n;
    int k = 0;
    for (const cJSON *e = list->child; e != NULL; e = e->next, k++) {
        struct myo_sweep_plan_item *it = &out->items[k];
        const cJSON *t = cJSON_GetObjectItemCaseSensitive(e, "time_limit_s");
        it->variant = dup_string(cJSON_GetObjectItemCaseSensitive(e, "variant"));
        it->request = dup_string(cJSON_GetObjectItemCaseSensitive(e, "request"));
        it->time_limit_s = cJSON_IsNumber(t) ? t->valuedouble : NAN;
        if (it->variant == NULL || it->request == NULL || !(it->time_limit_s > 0)) {
            st = it->variant == NULL &&
                         cJSON_IsString(cJSON_GetObjectItemCaseSensitive(e, "variant"))
                     ? MYO_E_NOMEM
                     : MYO_E_INVALID;
            break;
        }
        it->request_len = strlen(it->request);
    }
    cJSON_Delete(root);
    if (st != MYO_OK)
        myo_sweep_plan_deinit(out);
    return st;
}

void myo_sweep_plan_deinit(struct myo_sweep_plan *plan)
{
    for (int k = 0; plan->items != NULL && k < plan->n; k++) {
        free(plan->items[k].variant);
        free(plan->items[k].request);
    }
    free(plan->items);
    plan->items = NULL;
    plan->n = 0;
}

char *myo_sweep_row_with_job(const char *row, const char *job)
{
    /* a row starts {"index":N, (myo_sweep_encode_row, myo_sweep_encode_failed_row) */
    static const char head[] = "{\"index\":";
    if (row == NULL || strncmp(row, head, sizeof head - 1) != 0)
        return NULL;
    const char *comma = strchr(row, ',');
    char *q = myo_codec_encode_string(job, SIZE_MAX);
    if (comma == NULL || q == NULL) {
        free(q);
        return NULL;
    }
    size_t a = (size_t)(comma - row), ql = strlen(q), rest = strlen(comma);
    char *out = malloc(a + 7 + ql + rest + 1);
    if (out != NULL) {
        memcpy(out, row, a);
        memcpy(out + a, ",\"job\":", 7);
        memcpy(out + a + 7, q, ql);
        memcpy(out + a + 7 + ql, comma, rest + 1);
    }
    free(q);
    return out;
}
