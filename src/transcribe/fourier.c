/* src/transcribe/fourier.c — the Fourier-series transcription of paper eq. (12) (see fourier.h).
 *
 * DESIGN: owns the transcription's tables (grid, basis at the nodes, quadrature weights,
 * scaled demand, one step map per muscle), sized once in myo_fourier_new(). The NLP callbacks
 * read them and x only. Called by fourier_run.c and the unit tests; no I/O, no Ipopt.
 */
#include "fourier.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"

/* Largest entry of R^-1, the map from the orthonormal weights (RMS-1 columns) to the
 * coefficients of eq. (12). u(t) between the nodes is evaluated from alpha, beta, whose
 * rounding error is ~ eps q max|R^-1| |weights|: 1e6 keeps it near 1e-8. With w0 = pi / T
 * the raw basis loses a factor ~5.6 of conditioning per order (sines and cosines on a half
 * period are nearly dependent), so above order ~9 some high-order columns are dropped
 * (coefficient fixed at 0): their alpha, beta would not be numerically determined. */
#define MAX_AMPLIFICATION 1e6

/* ---------------------------------------------------------------------------------------- */
/* The first-order-hold step map                                                            */

/* I_n(x) = int_0^1 s^n exp(-x s) ds for x >= 0. Small and moderate x: the series
 * exp(-x) sum_j x^j n! / (n + j + 1)!, whose terms are all positive (no cancellation); large x:
 * the upward recurrence I_k = (k I_k-1 - exp(-x)) / x, which damps errors when x > k. */
static double expint_moment(int n, double x)
{
    if (x > 2.0 * n + 20.0) {
        double e = exp(-x), v = -expm1(-x) / x;
        for (int k = 1; k <= n; k++)
            v = (k * v - e) / x;
        return v;
    }
    double term = 1.0 / (n + 1), sum = term;
    for (int j = 0; j < 2000; j++) {
        term *= x / (n + j + 2);
        sum += term;
        if (term <= 1e-17 * sum)
            break;
    }
    return exp(-x) * sum;
}

/* J_n(x1, x2) = int_0^1 s^n (exp(-x1 s) - exp(-x2 s)) / (x2 - x1) ds, symmetric, x1, x2 >= 0;
 * at x1 = x2 it is int s^(n+1) exp(-x s) ds. Close arguments: with m the mean and d the gap,
 * (exp(-x1 s) - exp(-x2 s)) / (x2 - x1) = s exp(-m s) sinh(d s / 2) / (d s / 2), expanded in
 * its (positive) Taylor series; far ones: the difference quotient, which then loses at most
 * a factor m / d of accuracy. */
static double expint_divdiff(int n, double x1, double x2)
{
    double lo = fmin(x1, x2), hi = fmax(x1, x2), d = hi - lo;
    if (d > 1.0)
        return (expint_moment(n, lo) - expint_moment(n, hi)) / d;
    double m = 0.5 * (lo + hi), y = 0.25 * d * d, coef = 1.0, sum = 0.0;
    for (int j = 0; j < 10; j++) { /* coef = (d/2)^(2j) / (2j+1)! <= 4^-j / (2j+1)! */
        sum += coef * expint_moment(n + 2 * j + 1, m);
        coef *= y / ((2.0 * j + 2.0) * (2.0 * j + 3.0));
    }
    return sum;
}

void myo_foh_map_compute(const struct myo_fatigue_params *p, double h, struct myo_foh_map *map)
{
    /* Ma' = L u - a Ma with a = L + kf; Mf' = kf Ma - kr Mf (eqs. 4 and 6 with C = L (u - Ma)).
     * Eigenvalues -a and -kr. With r the time before the end of the step and s = r / h,
     * u(h - r) = u0 s + u1 (1 - s); the impulse responses are L exp(-a r) for Ma and
     * kf L (exp(-kr r) - exp(-a r)) / (a - kr) for Mf (Mf from Ma likewise, without L). */
    double L = p->ld, x1 = p->kr * h, x2 = (L + p->kf) * h;
    double lo = fmin(x1, x2), d = fabs(x2 - x1);
    double d0 = exp(-lo) * (d > 0.0 ? -expm1(-d) / d : 1.0); /* (e^-x1 - e^-x2) / (x2 - x1) */
    double i0 = expint_moment(0, x2), i1 = expint_moment(1, x2);
    double j0 = expint_divdiff(0, x1, x2), j1 = expint_divdiff(1, x1, x2);
    map->aa = exp(-x2);
    map->a0 = L * h * i1;
    map->a1 = L * h * (i0 - i1);
    map->ff = exp(-x1);
    map->fa = p->kf * h * d0;
    map->f0 = p->kf * L * h * h * j1;
    map->f1 = p->kf * L * h * h * (j0 - j1);
}

double myo_fourier_omega0(const struct myo_problem *problem)
{
    double w = problem->discretization.omega0_rad_s;
    return w > 0.0 ? w : M_PI / problem->horizon_s;
}

void myo_fourier_basis(int order, double omega0, double t, double *phi)
{
    /* paper eq. (12) */
    phi[0] = 1.0;
    for (int j = 1; j <= order; j++) {
        phi[2 * j - 1] = sin(j * omega0 * t);
        phi[2 * j] = cos(j * omega0 * t);
    }
}

/* ---------------------------------------------------------------------------------------- */
/* The transcription                                                                        */

struct myo_fourier {
    struct myo_nlp nlp;
    const struct myo_problem *problem;
    int n, N, order, q; /* muscles, intervals, series order, coefficients per muscle */
    int nv;             /* variables per muscle: the q weights of the orthonormal basis */
    int rows_node;      /* rows per node: 3 path rows per muscle and the moment band */
    bool impulse;       /* the zero-net-impulse row (see fourier.h) */
    double omega0, h, band;
    enum myo_objective_kind kind;
    int p;
    bool rest;
    bool kept[2 * MYO_FOURIER_ORDER_MAX + 1]; /* basis columns independent on the grid */
    double *bn;      /* (N + 1) q: the basis at the nodes, orthonormalised, RMS 1 per column */
    double *r;       /* q q, row-major upper triangle: phi(t_k)^T = bn_k^T R */
    double *rinv;    /* q q, R^-1 on the kept columns (0 elsewhere) */
    double *sa;      /* (N + 1) n nv: d Ma_ik / d v_i, v_i the weights of muscle i */
    double *sf;      /* (N + 1) n nv: d Mf_ik / d v_i */
    double *weight;  /* N + 1 quadrature weights of the objective */
    double *demand;  /* N + 1, relative to the full demand; < 0 marks a node of the ramp */
    double *impw;    /* N + 1 trapezoid weights of the hold phase / its duration */
    double *ma, *mf; /* (N + 1) n: node states of the point last evaluated (workspace) */
    double *imp;     /* n nv: gradient of the impulse row (workspace) */
    struct myo_foh_map foh[MYO_MUSCLES_MAX];
    double gain[MYO_MUSCLES_MAX]; /* moment gain / full demand */
};

static int var(const struct myo_fourier *f, int i, int j)
{
    return i * f->nv + j;
}

static size_t sidx(const struct myo_fourier *f, int k, int i)
{
    return ((size_t)k * (size_t)f->n + (size_t)i) * (size_t)f->nv;
}

static int row_base(const struct myo_fourier *f, int k)
{
    return k * f->rows_node;
}

/* The node states are linear in the variables (linear dynamics, initial state linear in u(0)). */
static void eval_states(struct myo_fourier *f, const double *x)
{
    for (int k = 0; k <= f->N; k++) {
        for (int i = 0; i < f->n; i++) {
            const double *a = f->sa + sidx(f, k, i), *b = f->sf + sidx(f, k, i);
            const double *v = x + var(f, i, 0);
            double ma = 0.0, mf = 0.0;
            for (int j = 0; j < f->nv; j++) {
                ma += a[j] * v[j];
                mf += b[j] * v[j];
            }
            f->ma[k * f->n + i] = ma;
            f->mf[k * f->n + i] = mf;
        }
    }
}

/* u_i(t_k) */
static double node_u(const struct myo_fourier *f, const double *x, int k, int i)
{
    const double *b = f->bn + (size_t)k * f->q, *d = x + var(f, i, 0);
    double u = 0.0;
    for (int j = 0; j < f->q; j++)
        u += b[j] * d[j];
    return u;
}

/* the objective's integrand and a muscle's scaled moment term (model.c) */
static double integrand(const struct myo_fourier *f, int i, double ma, double mf, double d[2],
                        double dd[3])
{
    return myo_model_integrand(f->kind, f->p, &f->problem->muscles[i].recruitment, ma, mf, d, dd);
}

static double moment(const struct myo_fourier *f, int i, double ma, double mf, double d[2],
                     double dd[3])
{
    return myo_model_moment_term(&f->problem->muscles[i].recruitment, f->gain[i], ma, mf, d, dd);
}

static int cb_bounds(void *self, double *x_l, double *x_u, double *g_l, double *g_u)
{
    struct myo_fourier *f = self;
    int n = f->n;
    for (int i = 0; i < n; i++) {
        /* a muscle that is not stimulated (max_excitation 0) has the series u = 0: its
         * coefficients are fixed (the path rows 0 <= u <= 0 would be equalities of a series
         * at every node, a degenerate system) */
        bool off = f->problem->muscles[i].max_excitation <= 0.0;
        for (int j = 0; j < f->q; j++) {
            /* the path rows bound u itself; a basis column that the grid cannot tell apart
             * from the others is fixed at 0 */
            x_l[var(f, i, j)] = f->kept[j] && !off ? -2e19 : 0.0;
            x_u[var(f, i, j)] = f->kept[j] && !off ? 2e19 : 0.0;
        }
    }
    for (int k = 0; k <= f->N; k++) {
        int r = row_base(f, k);
        for (int i = 0; i < n; i++) {
            /* eq. (13): u >= 0; and u <= max_excitation, the stimulation limit (u <= 1 is
             * implied by the next row) */
            double umax = f->problem->muscles[i].max_excitation;
            g_l[r] = 0.0, g_u[r] = umax > 0.0 && umax < 1.0 ? umax : 2e19, r++;
            g_l[r] = -2e19, g_u[r] = 1.0, r++; /* u + Mf <= 1: keeps C = L (u - Ma) exact */
            g_l[r] = -2e19, g_u[r] = 1.0, r++; /* Ma + Mf <= 1 (Mr >= 0) */
        }
        /* eq. (14) as a band around the demand, relative to the full demand; during the ramp
         * from rest the moment is only kept from exceeding the full demand (see fourier.h) */
        g_l[r] = f->demand[k] >= 0.0 ? f->demand[k] - f->band : -2e19;
        g_u[r] = f->demand[k] >= 0.0 ? f->demand[k] + f->band : 1.0 + f->band;
    }
    if (f->impulse)
        g_l[f->nlp.m - 1] = g_u[f->nlp.m - 1] = 0.0;
    return 0;
}

static int cb_f(void *self, const double *x, double *fv)
{
    struct myo_fourier *f = self;
    double d[2], dd[3], sum = 0.0;
    eval_states(f, x);
    for (int k = 0; k <= f->N; k++) {
        double s = 0.0;
        for (int i = 0; i < f->n; i++)
            s += integrand(f, i, f->ma[k * f->n + i], f->mf[k * f->n + i], d, dd);
        sum += f->weight[k] * s;
    }
    *fv = sum;
    return isfinite(sum) ? 0 : 1;
}

static int cb_grad_f(void *self, const double *x, double *grad)
{
    struct myo_fourier *f = self;
    double d[2], dd[3];
    eval_states(f, x);
    memset(grad, 0, sizeof(double) * (size_t)f->nlp.n);
    for (int k = 0; k <= f->N; k++) {
        for (int i = 0; i < f->n; i++) {
            integrand(f, i, f->ma[k * f->n + i], f->mf[k * f->n + i], d, dd);
            const double *a = f->sa + sidx(f, k, i), *b = f->sf + sidx(f, k, i);
            double *gi = grad + var(f, i, 0), w = f->weight[k];
            for (int j = 0; j < f->nv; j++)
                gi[j] += w * (d[0] * a[j] + d[1] * b[j]);
        }
    }
    return 0;
}

static int cb_g(void *self, const double *x, double *g)
{
    struct myo_fourier *f = self;
    int n = f->n;
    double d[2], dd[3], impulse = 0.0;
    eval_states(f, x);
    for (int k = 0; k <= f->N; k++) {
        int r = row_base(f, k);
        double mom = 0.0;
        for (int i = 0; i < n; i++) {
            double ma = f->ma[k * n + i], mf = f->mf[k * n + i], u = node_u(f, x, k, i);
            g[r++] = u;
            g[r++] = u + mf;
            g[r++] = ma + mf;
            mom += moment(f, i, ma, mf, d, dd);
        }
        g[r] = mom;
        impulse += f->impw[k] * (mom - f->demand[k]);
    }
    if (f->impulse)
        g[f->nlp.m - 1] = impulse;
    return 0;
}

/* The Jacobian is written in one fixed order, by structure and by values alike. */
static void jac_walk(struct myo_fourier *f, const double *x, int *row, int *col, double *val)
{
    int n = f->n, q = f->q, nv = f->nv, e = 0;
    double d[2] = {0.0, 0.0}, dd[3], *imp = f->imp;
#define PUT(rr, cc, vv)                                                                            \
    do {                                                                                           \
        if (row != NULL) {                                                                         \
            row[e] = (rr);                                                                         \
            col[e] = (cc);                                                                         \
        } else {                                                                                   \
            val[e] = (vv);                                                                         \
        }                                                                                          \
        e++;                                                                                       \
    } while (0)
    if (val != NULL)
        eval_states(f, x);
    if (f->impulse)
        memset(imp, 0, sizeof(double) * (size_t)(n * nv));
    for (int k = 0; k <= f->N; k++) {
        int r = row_base(f, k);
        const double *b = f->bn + (size_t)k * q;
        for (int i = 0; i < n; i++) {
            const double *sa = f->sa + sidx(f, k, i), *sf = f->sf + sidx(f, k, i);
            int v0 = var(f, i, 0);
            for (int j = 0; j < q; j++)
                PUT(r, v0 + j, b[j]);
            r++;
            for (int j = 0; j < nv; j++)
                PUT(r, v0 + j, b[j] + sf[j]);
            r++;
            for (int j = 0; j < nv; j++)
                PUT(r, v0 + j, sa[j] + sf[j]);
            r++;
        }
        for (int i = 0; i < n; i++) {
            const double *sa = f->sa + sidx(f, k, i), *sf = f->sf + sidx(f, k, i);
            if (val != NULL)
                moment(f, i, f->ma[k * n + i], f->mf[k * n + i], d, dd);
            for (int j = 0; j < nv; j++) {
                double dj = d[0] * sa[j] + d[1] * sf[j];
                PUT(r, var(f, i, j), dj);
                if (f->impulse && val != NULL)
                    imp[i * nv + j] += f->impw[k] * dj;
            }
        }
    }
    if (f->impulse)
        for (int j = 0; j < n * nv; j++)
            PUT(f->nlp.m - 1, j, imp[j]);
#undef PUT
}

static int cb_jac_structure(void *self, int *row, int *col)
{
    jac_walk(self, NULL, row, col, NULL);
    return 0;
}

static int cb_jac_values(void *self, const double *x, double *values)
{
    jac_walk(self, x, NULL, NULL, values);
    return 0;
}

/* Hessian: per muscle the lower triangle of the dense nv x nv block of its variables, row by
 * row; the muscles do not couple (objective and moment are sums over muscles). It is
 * sum_k S_ik^T H_ik S_ik with H_ik the 2 x 2 Hessian in (Ma, Mf) at node k. */
static int cb_hess_structure(void *self, int *row, int *col)
{
    struct myo_fourier *f = self;
    int e = 0;
    for (int i = 0; i < f->n; i++) {
        for (int a = 0; a < f->nv; a++) {
            for (int b = 0; b <= a; b++) {
                row[e] = var(f, i, a);
                col[e] = var(f, i, b);
                e++;
            }
        }
    }
    return 0;
}

static int cb_hess_values(void *self, const double *x, double sigma, const double *lambda,
                          double *val)
{
    struct myo_fourier *f = self;
    int n = f->n, nv = f->nv, tri = nv * (nv + 1) / 2;
    double d[2], dd[3], md[2], mdd[3];
    double lim = f->impulse ? lambda[f->nlp.m - 1] : 0.0;
    eval_states(f, x);
    memset(val, 0, sizeof(double) * (size_t)f->nlp.nnz_hess);
    for (int k = 0; k <= f->N; k++) {
        double lm = lambda[row_base(f, k) + 3 * n] + lim * f->impw[k];
        double w = sigma * f->weight[k];
        for (int i = 0; i < n; i++) {
            double ma = f->ma[k * n + i], mf = f->mf[k * n + i];
            integrand(f, i, ma, mf, d, dd);
            moment(f, i, ma, mf, md, mdd);
            double haa = w * dd[0] + lm * mdd[0], hfa = w * dd[1] + lm * mdd[1];
            double hff = w * dd[2] + lm * mdd[2];
            const double *sa = f->sa + sidx(f, k, i), *sf = f->sf + sidx(f, k, i);
            double *v = val + (size_t)i * tri;
            for (int a = 0; a < nv; a++) {
                double ta = haa * sa[a] + hfa * sf[a], tf = hfa * sa[a] + hff * sf[a];
                for (int b = 0; b <= a; b++)
                    *v++ += ta * sa[b] + tf * sf[b];
            }
        }
    }
    return 0;
}

/* Composite Simpson weights on the uniform grid; for odd N, Simpson's 3/8 rule on the last
 * three intervals (validation gives N >= 2 order + 1 >= 3, so odd N is at least 3). */
static void quadrature_weights(int N, double h, double *w)
{
    memset(w, 0, sizeof(double) * ((size_t)N + 1));
    if (N == 1) {
        w[0] = w[1] = 0.5 * h;
        return;
    }
    int simpson = N % 2 == 0 ? N : N - 3;
    for (int k = 0; k + 2 <= simpson; k += 2) {
        w[k] += h / 3.0;
        w[k + 1] += 4.0 * h / 3.0;
        w[k + 2] += h / 3.0;
    }
    if (simpson < N) {
        w[N - 3] += 3.0 * h / 8.0;
        w[N - 2] += 9.0 * h / 8.0;
        w[N - 1] += 9.0 * h / 8.0;
        w[N] += 3.0 * h / 8.0;
    }
}

/* Orthonormalises the basis columns at the nodes (modified Gram-Schmidt, twice), scaled to
 * RMS 1: phi(t_k)^T = bn_k^T R, and keeps R^-1 (coefficients = R^-1 weights). A column is
 * dropped (its coefficient fixed at 0) when it is numerically dependent on the previous ones
 * or when keeping it would make an entry of R^-1 exceed MAX_AMPLIFICATION (see there). */
static void orthonormalise(struct myo_fourier *f)
{
    int q = f->q, rows = f->N + 1;
    double *col = f->bn, *ri = f->rinv;
    for (int k = 0; k < rows; k++)
        myo_fourier_basis(f->order, f->omega0, (double)k * f->h, col + (size_t)k * q);
    memset(f->r, 0, sizeof(double) * (size_t)q * (size_t)q);
    memset(ri, 0, sizeof(double) * (size_t)q * (size_t)q);
    for (int j = 0; j < q; j++) {
        double norm0 = 0.0;
        for (int k = 0; k < rows; k++)
            norm0 += col[(size_t)k * q + j] * col[(size_t)k * q + j];
        for (int pass = 0; pass < 2; pass++) {
            for (int pj = 0; pj < j; pj++) {
                if (!f->kept[pj])
                    continue;
                double dot = 0.0;
                for (int k = 0; k < rows; k++)
                    dot += col[(size_t)k * q + pj] * col[(size_t)k * q + j];
                dot /= rows;
                f->r[pj * q + j] += dot;
                for (int k = 0; k < rows; k++)
                    col[(size_t)k * q + j] -= dot * col[(size_t)k * q + pj];
            }
        }
        double norm = 0.0;
        for (int k = 0; k < rows; k++)
            norm += col[(size_t)k * q + j] * col[(size_t)k * q + j];
        double s = sqrt(norm / rows);
        bool keep = norm0 > 0.0 && norm > 1e-24 * norm0;
        /* column j of R^-1: (e_j - sum_p R^-1_:p r_pj) / r_jj */
        double amp = 0.0;
        if (keep) {
            for (int pr = 0; pr < j; pr++) {
                double sum = 0.0;
                for (int pj = pr; pj < j; pj++)
                    sum += ri[pr * q + pj] * f->r[pj * q + j];
                ri[pr * q + j] = -sum / s;
                amp = fmax(amp, fabs(ri[pr * q + j]));
            }
            ri[j * q + j] = 1.0 / s;
            amp = fmax(amp, 1.0 / s);
            keep = amp <= MAX_AMPLIFICATION;
        }
        f->kept[j] = keep;
        if (!keep)
            for (int pr = 0; pr <= j; pr++)
                ri[pr * q + j] = 0.0;
        f->r[j * q + j] = keep ? s : 0.0;
        for (int k = 0; k < rows; k++)
            col[(size_t)k * q + j] = keep ? col[(size_t)k * q + j] / s : 0.0;
    }
}

/* Sensitivities of the node states to the weights: the step map applied to the basis, from
 * Mf(0) = 0 and Ma(0) = 0 (rest) or Ma(0) = L u(0) / (L + kf) (holding: Ma' = 0 at t = 0). */
static void sensitivities(struct myo_fourier *f)
{
    int n = f->n, q = f->q, nv = f->nv;
    for (int i = 0; i < n; i++) {
        const struct myo_fatigue_params *p = &f->problem->muscles[i].fatigue;
        double *a = f->sa + sidx(f, 0, i), *b = f->sf + sidx(f, 0, i);
        double hold = f->rest ? 0.0 : p->ld / (p->ld + p->kf);
        for (int j = 0; j < nv; j++) {
            a[j] = hold * f->bn[j];
            b[j] = 0.0;
        }
    }
    for (int k = 0; k < f->N; k++) {
        const double *b0 = f->bn + (size_t)k * q, *b1 = b0 + q;
        for (int i = 0; i < n; i++) {
            const struct myo_foh_map *m = &f->foh[i];
            const double *a = f->sa + sidx(f, k, i), *b = f->sf + sidx(f, k, i);
            double *a1 = f->sa + sidx(f, k + 1, i), *bf1 = f->sf + sidx(f, k + 1, i);
            for (int j = 0; j < nv; j++) {
                a1[j] = m->aa * a[j] + m->a0 * b0[j] + m->a1 * b1[j];
                bf1[j] = m->fa * a[j] + m->ff * b[j] + m->f0 * b0[j] + m->f1 * b1[j];
            }
        }
    }
}

enum myo_status myo_fourier_new(const struct myo_problem *problem, double band, bool impulse,
                                struct myo_fourier **out, struct myo_error *err)
{
    int n = problem->n_muscles, N = problem->discretization.intervals;
    struct myo_fourier *f = calloc(1, sizeof *f);
    if (f == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the Fourier transcription");
    f->problem = problem;
    f->n = n;
    f->N = N;
    f->order = problem->discretization.order;
    f->q = 2 * f->order + 1;
    f->nv = f->q;
    f->rows_node = 3 * n + 1;
    f->impulse = impulse;
    f->omega0 = myo_fourier_omega0(problem);
    f->h = problem->horizon_s / N;
    f->band = band;
    f->kind = problem->objective.kind;
    f->p = problem->objective.exponent;
    f->rest = problem->initial_state.kind == MYO_INITIAL_REST;
    size_t nodes = (size_t)N + 1, sens = nodes * (size_t)n * (size_t)f->nv;
    f->bn = malloc(sizeof(double) * nodes * (size_t)f->q);
    f->r = malloc(sizeof(double) * (size_t)f->q * (size_t)f->q);
    f->rinv = malloc(sizeof(double) * (size_t)f->q * (size_t)f->q);
    f->sa = malloc(sizeof(double) * sens);
    f->sf = malloc(sizeof(double) * sens);
    f->weight = malloc(sizeof(double) * nodes);
    f->demand = malloc(sizeof(double) * nodes);
    f->impw = malloc(sizeof(double) * nodes);
    f->ma = malloc(sizeof(double) * nodes * (size_t)n);
    f->mf = malloc(sizeof(double) * nodes * (size_t)n);
    f->imp = malloc(sizeof(double) * (size_t)n * (size_t)f->nv);
    if (f->imp == NULL || f->impw == NULL || f->rinv == NULL || f->bn == NULL || f->r == NULL ||
        f->sa == NULL || f->sf == NULL || f->weight == NULL || f->demand == NULL || f->ma == NULL ||
        f->mf == NULL) {
        myo_fourier_free(f);
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for a %d-interval transcription", N);
    }
    double dref = myo_model_demand_nm(&problem->load);
    /* the hold phase: all of it, or from the end of the ramp from rest */
    double hold_from = f->rest ? problem->initial_state.ramp_s * (1.0 - 1e-12) : 0.0;
    int first = N;
    for (int k = 0; k <= N; k++) {
        double t = (double)k * f->h;
        f->demand[k] = t >= hold_from ? myo_demand_at(problem, t) / dref : -1.0;
        if (t >= hold_from && k < first)
            first = k;
    }
    memset(f->impw, 0, sizeof(double) * nodes);
    for (int k = first; k < N; k++) {
        double w = 0.5 / (N - first); /* trapezoid, divided by the hold's duration */
        f->impw[k] += w;
        f->impw[k + 1] += w;
    }
    quadrature_weights(N, f->h, f->weight);
    for (int i = 0; i < n; i++) {
        myo_foh_map_compute(&problem->muscles[i].fatigue, f->h, &f->foh[i]);
        f->gain[i] = myo_model_moment_gain(&problem->muscles[i]) / dref;
    }
    orthonormalise(f);
    sensitivities(f);
    int nv = f->nv;
    f->nlp.n = n * nv;
    f->nlp.m = (N + 1) * f->rows_node + (impulse ? 1 : 0);
    /* per node and muscle: u, u + Mf, Ma + Mf, moment: nv = q entries each */
    f->nlp.nnz_jac = (N + 1) * n * 4 * nv + (impulse ? n * nv : 0);
    f->nlp.nnz_hess = n * nv * (nv + 1) / 2;
    f->nlp.self = f;
    f->nlp.bounds = cb_bounds;
    f->nlp.eval_f = cb_f;
    f->nlp.eval_grad_f = cb_grad_f;
    f->nlp.eval_g = cb_g;
    f->nlp.jac_structure = cb_jac_structure;
    f->nlp.jac_values = cb_jac_values;
    f->nlp.hess_structure = cb_hess_structure;
    f->nlp.hess_values = cb_hess_values;
    *out = f;
    return MYO_OK;
}

void myo_fourier_free(struct myo_fourier *f)
{
    if (f == NULL)
        return;
    free(f->bn);
    free(f->r);
    free(f->rinv);
    free(f->sa);
    free(f->sf);
    free(f->weight);
    free(f->demand);
    free(f->impw);
    free(f->ma);
    free(f->mf);
    free(f->imp);
    free(f);
}

const struct myo_nlp *myo_fourier_nlp(const struct myo_fourier *f)
{
    return &f->nlp;
}

void myo_fourier_node_states(const struct myo_fourier *f, const double *x, double *ma, double *mf)
{
    for (int k = 0; k <= f->N; k++) {
        for (int i = 0; i < f->n; i++) {
            const double *a = f->sa + sidx(f, k, i), *b = f->sf + sidx(f, k, i);
            const double *v = x + var(f, i, 0);
            double sa = 0.0, sf = 0.0;
            for (int j = 0; j < f->nv; j++) {
                sa += a[j] * v[j];
                sf += b[j] * v[j];
            }
            ma[k * f->n + i] = sa;
            mf[k * f->n + i] = sf;
        }
    }
}

void myo_fourier_coefficients(const struct myo_fourier *f, const double *x, double *coef)
{
    /* u(t_k) = bn_k^T d = phi(t_k)^T c with c = R^-1 d (dropped columns: 0) */
    int q = f->q;
    for (int i = 0; i < f->n; i++) {
        const double *d = x + var(f, i, 0);
        double *c = coef + (size_t)i * q;
        for (int j = 0; j < q; j++) {
            double s = 0.0;
            for (int l = j; l < q; l++)
                s += f->rinv[j * q + l] * (f->kept[l] ? d[l] : 0.0);
            c[j] = s;
        }
    }
}

void myo_fourier_set_coefficients(const struct myo_fourier *f, const double *coef, double *x)
{
    int q = f->q;
    for (int i = 0; i < f->n; i++) {
        const double *c = coef + (size_t)i * q;
        double *d = x + var(f, i, 0);
        for (int j = 0; j < q; j++) {
            double s = 0.0;
            for (int l = j; l < q; l++)
                s += f->r[j * q + l] * (f->kept[l] ? c[l] : 0.0);
            d[j] = f->kept[j] ? s : 0.0;
        }
    }
}

void myo_fourier_initial_guess(const struct myo_fourier *f, const struct myo_traj *guess, double *x)
{
    /* the guess's excitation u = Ma + C / L at the nodes (right limits; the left one at t_N),
     * projected on the orthonormal basis: the least-squares fit at the nodes. (Its Ma(0)
     * follows from u(0).) */
    int n = f->n, N = f->N, q = f->q;
    const struct myo_muscle *muscles = f->problem->muscles;
    for (int i = 0; i < n; i++) {
        double *d = x + var(f, i, 0);
        memset(d, 0, sizeof(double) * (size_t)q);
        for (int k = 0; k <= N; k++) {
            double u = myo_traj_excitation(guess, muscles, k < N ? k : N - 1, guess->t[k], i);
            const double *b = f->bn + (size_t)k * q;
            for (int j = 0; j < q; j++)
                d[j] += b[j] * u / (N + 1);
        }
    }
}
