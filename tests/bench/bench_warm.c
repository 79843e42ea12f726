/* tests/bench/bench_warm.c — does a warm start between neighbours of a sweep pay?
 *
 * Reads a sweep document (api/schemas/sweep.schema.json), expands it (myo_sweep_expand) and
 * solves every variant twice in this one process: cold (myo_solve, what `myoshare sweep`
 * does) and, where the variant has a neighbour (the previous value of the grid's last numeric
 * axis), warm from the neighbour's warm result (myo_solve_from, what `myoshare sweep
 * --warm-start` does along a chain). One process for both, after a throwaway solve, so that
 * neither pays the first solve's start-up (page faults, Ipopt's set-up: 50-80 ms measured)
 * and the wall times compare the solves alone; the order of the two alternates from variant
 * to variant. Prints one line per variant (iterations, wall, objective of each, and the
 * relative difference of the objectives), then the totals over the variants that have a
 * neighbour. Wall times on a busy machine are noisy: the iterations are the solid measure.
 *
 *   bench_warm SWEEP.json
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "myoshare/codec.h"
#include "myoshare/solve.h"
#include "myoshare/sweep.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf != NULL && (got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            char *b = realloc(buf, cap *= 2);
            if (b == NULL)
                free(buf);
            buf = b;
        }
    }
    fclose(f);
    *len = n;
    return buf;
}

static bool solve(const struct myo_problem *p, const struct myo_result *from, struct myo_result *r,
                  double *wall)
{
    struct myo_error err;
    double t0 = now_s();
    enum myo_status st = myo_solve_from(p, from, NULL, r, &err);
    *wall = now_s() - t0;
    if (st != MYO_OK)
        fprintf(stderr, "bench_warm: solve failed: %s\n", err.message);
    return st == MYO_OK;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: bench_warm SWEEP.json\n");
        return 2;
    }
    size_t len = 0;
    char *text = slurp(argv[1], &len);
    if (text == NULL) {
        fprintf(stderr, "bench_warm: cannot read %s\n", argv[1]);
        return 1;
    }
    struct myo_sweep sweep;
    struct myo_error_list errors;
    if (myo_sweep_expand(text, len, NULL, &sweep, &errors) != MYO_OK) {
        fprintf(stderr, "bench_warm: %s: %s\n", errors.items[0].pointer, errors.items[0].message);
        return 1;
    }
    free(text);
    static struct myo_problem p;
    struct myo_result cold, warm, prev;
    myo_result_init(&prev);
    int it_cold = 0, it_warm = 0, nb = 0;
    double w_cold = 0.0, w_warm = 0.0;
    for (int k = 0; k < sweep.n_variants; k++) {
        const struct myo_sweep_variant *v = &sweep.variants[k];
        if (myo_codec_decode_request(v->request, v->request_len, NULL, &p, &errors) != MYO_OK)
            return 1;
        double wc = 0.0, ww = 0.0;
        if (k == 0) { /* the throwaway solve: the process's start-up */
            if (!solve(&p, NULL, &cold, &wc))
                return 1;
            myo_result_deinit(&cold);
        }
        bool has = v->neighbour >= 0;
        bool ok;
        if (k % 2 == 0)
            ok = solve(&p, NULL, &cold, &wc) && solve(&p, has ? &prev : NULL, &warm, &ww);
        else
            ok = solve(&p, has ? &prev : NULL, &warm, &ww) && solve(&p, NULL, &cold, &wc);
        if (!ok)
            return 1;
        double rel = (warm.solver.objective - cold.solver.objective) / cold.solver.objective;
        printf("%-40s cold %-8s %4d it %7.3f s %.8g | warm %-8s %4d it %7.3f s %.8g | %+.2e%s\n",
               v->variant, myo_outcome_str(cold.solver.status), cold.solver.iterations, wc,
               cold.solver.objective, myo_outcome_str(warm.solver.status), warm.solver.iterations,
               ww, warm.solver.objective, rel, has ? "" : "  (no neighbour: both cold)");
        if (has) {
            nb++;
            it_cold += cold.solver.iterations;
            it_warm += warm.solver.iterations;
            w_cold += wc;
            w_warm += ww;
        }
        myo_result_deinit(&cold);
        myo_result_deinit(&prev);
        prev = warm;
    }
    myo_result_deinit(&prev);
    printf("%d variants with a neighbour: cold %d it %.3f s, warm %d it %.3f s (iterations x%.2f, "
           "wall x%.2f)\n",
           nb, it_cold, w_cold, it_warm, w_warm, nb ? (double)it_warm / it_cold : 0.0,
           nb ? w_warm / w_cold : 0.0);
    myo_sweep_deinit(&sweep);
    return 0;
}
