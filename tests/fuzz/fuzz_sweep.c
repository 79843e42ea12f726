/* tests/fuzz/fuzz_sweep.c — libFuzzer target: the sweep expansion (src/codec/sweep.c).
 *
 * Any input must expand to MYO_OK or to a listed error, never crash. Every error names a
 * terminated pointer into the sweep document; a valid sweep has between 1 and the limit of
 * variants, each a request that the request decoder accepts on its own, and a description that
 * is a JSON object; its summary CSV can be written. The same input read as the service's
 * stored plan (myo_sweep_plan_decode) is a plan or refused, never a crash.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "myoshare/codec.h"
#include "myoshare/sweep.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void die(const char *what, const char *text)
{
    fprintf(stderr, "fuzz_sweep: %s\n%s\n", what, text != NULL ? text : "");
    abort();
}

/* The service reads a stored plan back (src/jobs/sweeps.c): any text is a plan or refused. */
static void plan_decode(const uint8_t *data, size_t size)
{
    struct myo_sweep_plan plan;
    enum myo_status st = myo_sweep_plan_decode((const char *)data, size, &plan);
    if (st != MYO_OK && (plan.n != 0 || plan.items != NULL))
        die("a refused plan must be empty", NULL);
    for (int k = 0; st == MYO_OK && k < plan.n; k++)
        if (plan.items[k].request == NULL || plan.items[k].variant == NULL ||
            strlen(plan.items[k].request) != plan.items[k].request_len ||
            !(plan.items[k].time_limit_s > 0))
            die("a plan's entry has its texts and a positive time limit", NULL);
    myo_sweep_plan_deinit(&plan);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct myo_problem pb;
    struct myo_sweep sw;
    struct myo_error_list errors;
    plan_decode(data, size);
    enum myo_status st = myo_sweep_expand((const char *)data, size, NULL, &sw, &errors);
    if (st != MYO_OK) {
        if (errors.count < 1 || errors.items[0].code != st || st < 0)
            die("a failed expansion must list its first error", NULL);
        if (sw.n_variants != 0 || sw.variants != NULL)
            die("a failed expansion must leave the sweep empty", NULL);
        for (int i = 0; i < errors.count; i++) {
            const char *p = errors.items[i].pointer;
            if (memchr(p, '\0', sizeof errors.items[i].pointer) == NULL)
                die("unterminated pointer", NULL);
            if (p[0] != '\0' && p[0] != '/')
                die("a pointer must be empty or start with '/'", p);
        }
        char *doc = myo_codec_encode_problem(422, "Unprocessable Content", NULL, &errors);
        if (doc == NULL)
            die("the problem document must encode", NULL);
        free(doc);
        return 0;
    }
    if (sw.n_variants < 1 || sw.n_variants > MYO_SWEEP_VARIANTS_DEFAULT)
        die("a valid sweep has 1 to 100 variants", NULL);
    char **rows = calloc((size_t)sw.n_variants, sizeof *rows);
    if (rows == NULL)
        die("out of memory", NULL);
    for (int k = 0; k < sw.n_variants; k++) {
        const struct myo_sweep_variant *v = &sw.variants[k];
        if (v->request == NULL || strlen(v->request) != v->request_len)
            die("a variant's request is a string of request_len bytes", v->request);
        if (myo_codec_decode_request(v->request, v->request_len, NULL, &pb, &errors) != MYO_OK)
            die("a variant's request must decode alone", v->request);
        if (v->variant == NULL || v->variant[0] != '{')
            die("a variant's description is an object", v->variant);
        rows[k] = myo_sweep_encode_failed_row(k, v->variant, "cancelled", "fuzz", 0);
        if (rows[k] == NULL)
            die("a row must encode", v->variant);
    }
    char *summary = myo_sweep_encode_summary(sw.n_variants, rows);
    struct myo_error err;
    char *csv = summary != NULL ? myo_sweep_summary_csv(summary, strlen(summary), &err) : NULL;
    if (csv == NULL)
        die("the summary (its descriptions are JSON) must give a CSV", summary);
    free(csv);
    free(summary);
    for (int k = 0; k < sw.n_variants; k++)
        free(rows[k]);
    free(rows);
    myo_sweep_deinit(&sw);
    return 0;
}
