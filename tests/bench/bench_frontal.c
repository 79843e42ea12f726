/* tests/bench/bench_frontal.c — the frontal factorization (src/linalg/frontal.c) on the KKT
 * matrices of the collocation, for people to read.
 *
 * Each case builds the transcription at its static-strategy starting point and the KKT matrix
 * Ipopt factorizes there, with Ipopt's structure: the variables, a slack for every row whose
 * bounds differ, a multiplier for every row;
 *
 *     [ W + S_x     0      J_c^T  J_d^T ]
 *     [    0       S_s       0     -I   ]
 *     [   J_c       0        0      0   ]
 *     [   J_d      -I        0      0   ]
 *
 * with W the Hessian of the Lagrangian at multipliers MULTIPLIER, S the barrier diagonals
 * mu / distance^2 at mu MU, and a diagonal on the constraint rows that is there but zero
 * (Ipopt's -delta_c). Then the analysis, and the fastest of reps factorizations in the
 * analysis's order (keep restored every time) and of reps in the order the previous one took
 * (frontal.h, as in a solve), and of the solves, with the Schur updates' multiply-adds
 * (myo_frontal_info.ops: how the work grows with the muscles, whatever the machine) and the
 * last solve's relative residual. The numbers in docs/performance.md ("The frontal
 * factorization", and issue 22's "cost of one iteration") come from here.
 *
 *   bench_frontal [reps [CASE]]     (default 30; CASE: only the cases whose name contains it)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "linalg/frontal.h"
#include "model/trajectory.h"
#include "myoshare/problem.h"
#include "transcribe/collocation.h"
#include "transcribe/static_opt.h"

enum { MAX_MUSCLES = 30 };
static const double MU = 1e-3, MULTIPLIER = 0.01;

struct kkt {
    int n, nz;
    int *irn, *icn;
    double *val;
    int rows; /* constraint rows: the inertia Ipopt wants has that many negative eigenvalues */
};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void push(struct kkt *k, int i, int j, double v)
{
    k->irn[k->nz] = i + 1;
    k->icn[k->nz] = j + 1;
    k->val[k->nz++] = v;
}

/* mu / distance^2 to the finite bounds of a value v in [lo, hi] */
static double barrier(double v, double lo, double hi)
{
    double s = 0.0;
    if (isfinite(lo))
        s += MU / pow(fmax(v - lo, 1e-8), 2);
    if (isfinite(hi))
        s += MU / pow(fmax(hi - v, 1e-8), 2);
    return s;
}

static int build(const struct myo_problem *p, struct kkt *k)
{
    struct myo_traj traj;
    memset(&traj, 0, sizeof traj);
    struct myo_colloc *c = NULL;
    struct myo_error err;
    if (myo_traj_init(&traj, p->n_muscles, p->discretization.intervals, &err) != MYO_OK)
        return -1;
    myo_traj_problem_grid(&traj, p);
    double endurance = -1.0;
    myo_static_strategy(p, &traj, &endurance);
    if (myo_colloc_new(p, &traj, 0.0, true, &c, &err) != MYO_OK) {
        myo_traj_deinit(&traj);
        return -1;
    }
    const struct myo_nlp *nlp = myo_colloc_nlp(c);
    int n = nlp->n, m = nlp->m;
    double *x = malloc(sizeof(double) * (size_t)n), *xl = malloc(sizeof(double) * (size_t)n);
    double *xu = malloc(sizeof(double) * (size_t)n), *gl = malloc(sizeof(double) * (size_t)m);
    double *gu = malloc(sizeof(double) * (size_t)m), *g = malloc(sizeof(double) * (size_t)m);
    double *lambda = malloc(sizeof(double) * (size_t)m);
    int *hr = malloc(sizeof(int) * (size_t)nlp->nnz_hess),
        *hc = malloc(sizeof(int) * (size_t)nlp->nnz_hess);
    double *hv = malloc(sizeof(double) * (size_t)nlp->nnz_hess);
    int *jr = malloc(sizeof(int) * (size_t)nlp->nnz_jac),
        *jc = malloc(sizeof(int) * (size_t)nlp->nnz_jac);
    double *jv = malloc(sizeof(double) * (size_t)nlp->nnz_jac);
    myo_colloc_pack(c, &traj, x);
    nlp->bounds(nlp->self, xl, xu, gl, gu);
    nlp->eval_g(nlp->self, x, g);
    for (int i = 0; i < m; i++)
        lambda[i] = MULTIPLIER;
    nlp->hess_structure(nlp->self, hr, hc);
    nlp->hess_values(nlp->self, x, 1.0, lambda, hv);
    nlp->jac_structure(nlp->self, jr, jc);
    nlp->jac_values(nlp->self, x, jv);
    int slacks = 0;
    for (int i = 0; i < m; i++)
        slacks += gl[i] != gu[i];
    size_t cap =
        (size_t)nlp->nnz_hess + (size_t)nlp->nnz_jac + (size_t)n + 3 * (size_t)slacks + (size_t)m;
    k->irn = malloc(sizeof(int) * cap);
    k->icn = malloc(sizeof(int) * cap);
    k->val = malloc(sizeof(double) * cap);
    k->n = n + slacks + m;
    k->nz = 0;
    k->rows = m;
    for (int e = 0; e < nlp->nnz_hess; e++) /* the lower triangle */
        push(k, hr[e] > hc[e] ? hr[e] : hc[e], hr[e] > hc[e] ? hc[e] : hr[e], hv[e]);
    for (int j = 0; j < n; j++)
        push(k, j, j, barrier(x[j], xl[j], xu[j]));
    int *slack_of = malloc(sizeof(int) * (size_t)m);
    for (int i = 0, s = 0; i < m; i++) {
        slack_of[i] = -1;
        if (gl[i] == gu[i])
            continue;
        /* the slack where g is, pushed into its bounds */
        double lo = gl[i], hi = gu[i], v = fmin(fmax(g[i], lo), hi);
        double push_in = 1e-2 * fmax(1.0, fabs(v));
        if (isfinite(lo) && isfinite(hi))
            push_in = fmin(push_in, 0.5 * (hi - lo));
        if (isfinite(lo) && v < lo + push_in)
            v = lo + push_in;
        if (isfinite(hi) && v > hi - push_in)
            v = hi - push_in;
        slack_of[i] = n + s;
        push(k, n + s, n + s, barrier(v, lo, hi));
        s++;
    }
    for (int e = 0; e < nlp->nnz_jac; e++)
        push(k, n + slacks + jr[e], jc[e], jv[e]);
    for (int i = 0; i < m; i++) {
        if (slack_of[i] >= 0)
            push(k, n + slacks + i, slack_of[i], -1.0);
        push(k, n + slacks + i, n + slacks + i, 0.0);
    }
    free(slack_of);
    free(x);
    free(xl);
    free(xu);
    free(gl);
    free(gu);
    free(g);
    free(lambda);
    free(hr);
    free(hc);
    free(hv);
    free(jr);
    free(jc);
    free(jv);
    myo_colloc_free(c);
    myo_traj_deinit(&traj);
    return 0;
}

static const char *only; /* run only the cases whose name contains it */

static void run(const char *name, const struct myo_problem *p, int reps)
{
    struct kkt k;
    if (only != NULL && strstr(name, only) == NULL)
        return;
    if (build(p, &k) != 0) {
        printf("| %s | could not build the transcription |\n", name);
        return;
    }
    int n = k.n, nz = k.nz;
    int *keep = malloc(sizeof(int) * MYO_FRONTAL_KEEP(n));
    int *work = malloc(sizeof(int) * myo_frontal_analyse_work(n, nz));
    struct myo_frontal_info planned, first = {0}, info = {.status = MYO_FRONTAL_OK};
    double t0 = now();
    myo_frontal_analyse(n, nz, k.irn, k.icn, keep, work, &planned);
    double analyse_s = now() - t0;
    free(work);
    size_t la = planned.need_doubles, liw = planned.need_ints;
    double *a = malloc(sizeof(double) * la);
    int *iw = malloc(sizeof(int) * liw);
    int *keep0 = malloc(sizeof(int) * MYO_FRONTAL_KEEP(n));
    memcpy(keep0, keep, sizeof(int) * MYO_FRONTAL_KEEP(n));
    double *rhs = malloc(sizeof(double) * (size_t)n);
    /* pass 0: every factorization in the analysis's order (keep restored each time); pass 1:
     * each in the order the previous one took, as in a solve */
    double factor_s[2] = {INFINITY, INFINITY}, solve_s = INFINITY;
    for (int pass = 0; pass < 2 && info.status == MYO_FRONTAL_OK; pass++)
        for (int r = 0; r < reps; r++) {
            if (pass == 0)
                memcpy(keep, keep0, sizeof(int) * MYO_FRONTAL_KEEP(n));
            double t;
            for (;;) { /* as Ipopt does: more room when asked */
                memcpy(a, k.val, sizeof(double) * (size_t)nz);
                t0 = now();
                myo_frontal_factor(n, nz, k.irn, k.icn, a, la, iw, liw, keep, 1e-8, &info);
                t = now() - t0;
                if (info.status != MYO_FRONTAL_NEED_DOUBLES && info.status != MYO_FRONTAL_NEED_INTS)
                    break;
                la = info.need_doubles > la ? 2 * info.need_doubles : la;
                liw = info.need_ints > liw ? 2 * info.need_ints : liw;
                a = realloc(a, sizeof(double) * la);
                iw = realloc(iw, sizeof(int) * liw);
                /* the order is unchanged, the front's capacity may have grown: keep it for
                 * the factorizations in the analysis's order too */
                keep0[2 * n] = keep[2 * n];
            }
            if (info.status != MYO_FRONTAL_OK)
                break;
            if (pass == 0)
                first = info;
            factor_s[pass] = t < factor_s[pass] ? t : factor_s[pass];
            for (int i = 0; i < n; i++)
                rhs[i] = sin(1.0 + i);
            t0 = now();
            myo_frontal_solve(n, a, iw, rhs);
            t = now() - t0;
            solve_s = t < solve_s ? t : solve_s;
        }
    /* the relative residual of the last solve, |A x - b|_inf / |b|_inf */
    double resid = 0.0, bmax = 0.0;
    if (info.status == MYO_FRONTAL_OK) {
        double *ax = calloc((size_t)n, sizeof(double));
        for (int e = 0; e < nz; e++) {
            int i = k.irn[e] - 1, j = k.icn[e] - 1;
            ax[i] += k.val[e] * rhs[j];
            if (i != j)
                ax[j] += k.val[e] * rhs[i];
        }
        for (int i = 0; i < n; i++) {
            resid = fmax(resid, fabs(ax[i] - sin(1.0 + i)));
            bmax = fmax(bmax, fabs(sin(1.0 + i)));
        }
        free(ax);
    }
    if (info.status != MYO_FRONTAL_OK)
        printf("| %s | status %d |\n", name, (int)info.status);
    else
        printf("| %s | %d | %d | %d | %d / %d | %d / %d | %zu | %.3g | %d (%d rows) | %.2f | %.3f "
               "| %.3f | %.3f | %.1e |\n",
               name, n, nz, planned.max_front, first.max_front, info.max_front, first.delayed,
               info.delayed, info.factor_size, info.ops, info.negative_eigenvalues, k.rows,
               1e3 * analyse_s, 1e3 * factor_s[0], 1e3 * factor_s[1], 1e3 * solve_s, resid / bmax);
    free(keep0);
    free(rhs);
    free(a);
    free(iw);
    free(keep);
    free(k.irn);
    free(k.icn);
    free(k.val);
}

static void paper(struct myo_problem *p, enum myo_objective_kind kind, double horizon_s, int n)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    p->objective.kind = kind;
    p->horizon_s = horizon_s;
    p->discretization.intervals = n;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 30;
    if (reps < 1)
        reps = 1;
    only = argc > 2 ? argv[2] : NULL;
    printf("frontal factorization of the collocation's KKT matrix at the starting point; the "
           "fastest of %d, in ms: in the analysis's order, and each in the order the previous "
           "factorization took (as in a solve)\n\n",
           reps);
    printf("| case | unknowns | entries | front planned | front: analysis's order / learned | "
           "waits | L entries | multiply-adds | negative | analyse | factor: analysis's order | "
           "factor: learned "
           "| solve | residual |\n");
    printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    struct myo_problem p;
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0, 300);
    run("paper fatigue 20 s, 300 intervals", &p, reps);
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0, 300);
    run("paper activation 20 s, 300 intervals", &p, reps);
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0, 3000);
    run("paper fatigue 20 s, 3000 intervals", &p, reps > 10 ? reps / 3 : reps);
    /* 10, 20, 30 muscles: the three flexors copied (more capacity for the same load) */
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0, 200);
    for (int i = 3; i < MAX_MUSCLES; i++) {
        p.muscles[i] = p.muscles[i % 3];
        snprintf(p.muscles[i].name, sizeof p.muscles[i].name, "copy%d", i);
    }
    p.n_muscles = 10;
    run("10 muscles fatigue 20 s, 200 intervals", &p, reps);
    p.n_muscles = 20;
    run("20 muscles fatigue 20 s, 200 intervals", &p, reps > 10 ? reps / 3 : reps);
    p.n_muscles = 30;
    run("30 muscles fatigue 20 s, 200 intervals", &p, reps > 10 ? reps / 3 : reps);
    return 0;
}
