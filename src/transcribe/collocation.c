/* src/transcribe/collocation.c — exact hold discretization (see collocation.h). */
#include "collocation.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"

/* One term of the sparse map from the solver's variables y to the transcription's x, or of a
 * derivative pulled back through it: out[o] += coef * in[i]. */
struct pull {
    int in, out;
    double coef;
};

struct myo_colloc {
    struct myo_nlp nlp;   /* what the optimizer sees: variables y, path rows as bounds */
    struct myo_nlp inner; /* the transcription in x = (Ma, Mf, s), path rows as rows */
    const struct myo_problem *problem;
    int n, intervals, rows_per_interval;
    bool use_mid, skip_node0, shortfall;
    bool has_band; /* the problem has a midpoint band (use_mid: its rows are in the NLP) */
    int n_base;    /* variables before the shortfall block */
    double horizon_s;
    double discount_s;
    double mid_band;
    int p;
    enum myo_objective_kind kind;
    double reg;
    double *h;                    /* intervals */
    const double *t;              /* the grid's nodes (borrowed from the grid trajectory) */
    struct myo_hold_map *full;    /* intervals * n */
    struct myo_hold_map *half;    /* intervals * n */
    double gain[MYO_MUSCLES_MAX]; /* moment gain / reference demand */
    double ld[MYO_MUSCLES_MAX], rho[MYO_MUSCLES_MAX];
    /* the muscles with 0 < max_excitation < 1, which get two rows per interval after the path
     * rows ("the stimulation limit rows", below) */
    int n_lim;
    int lim[MYO_MUSCLES_MAX];
    /* free final time (myo_colloc_new_free_time): the variable T after the states scales the
     * grid, h_k = hd_k T; the maps full and half are those of the T last evaluated (refresh())
     * and d1, d2 their derivatives in the step */
    bool free_time;
    double t_ref, t_max, t_fixed; /* t_fixed: the ramp's end, whose intervals do not scale */
    double t_min_frac;            /* T >= t_fixed + t_min_frac (t_ref - t_fixed) */
    double *hd;                   /* h_k = hd_k (T - t_fixed) after the ramp, fixed on it */
    struct myo_hold_map *full_d1, *full_d2, *half_d1, *half_d2;
    double *demand_node; /* intervals + 1, scaled by the reference demand */
    double *demand_mid;  /* intervals */
    /* the bounds of the moment rows, scaled like demand_node: at the midpoints the band (a
     * task profile's, or demand_mid -+ mid_band), +-2e19 in a rest phase of a profile, where
     * the muscles are free; node_free: the node's row is free (a rest) */
    double *mid_lo, *mid_hi;
    unsigned char *node_free;
    /* the reparametrization (see myo_colloc_new): x = T y + x_off */
    struct pull *tmap; /* x[out] += coef * y[in], grouped by out */
    int n_tmap;
    double *x_off;
    int *keep; /* outer row -> inner row */
    struct pull *jac_pull, *hess_pull;
    int n_jac_pull, n_hess_pull;
    int *jac_row, *jac_col, *hess_row, *hess_col; /* outer structures */
    /* work vectors: xb inner.n, gb and lb inner.m, vb max(inner.n, inner nonzeros) */
    double *xb, *gb, *vb, *lb;
};

/* variable layout: node k holds [Ma_0, Mf_0, ..., Ma_n-1, Mf_n-1, s_0 .. s_n-1] (no s at N) */
static int ima(const struct myo_colloc *c, int k, int i)
{
    return k * 3 * c->n + 2 * i;
}

static int imf(const struct myo_colloc *c, int k, int i)
{
    return k * 3 * c->n + 2 * i + 1;
}

static int is(const struct myo_colloc *c, int k, int i)
{
    return k * 3 * c->n + 2 * c->n + i;
}

static int isig(const struct myo_colloc *c, int k)
{
    return c->n_base + k;
}

static int itime(const struct myo_colloc *c)
{
    return c->n_base;
}

/* Free final time: the held-drive maps of every interval at the T of x (no allocation). */
static void refresh(struct myo_colloc *c, const double *x)
{
    if (!c->free_time)
        return;
    double T = x[itime(c)];
    for (int k = 0; k < c->intervals; k++) {
        double h = c->hd[k] > 0.0 ? c->hd[k] * (T - c->t_fixed) : c->h[k];
        for (int i = 0; i < c->n; i++) {
            const struct myo_fatigue_params *p = &c->problem->muscles[i].fatigue;
            int e = k * c->n + i;
            myo_hold_map_compute(p, h, &c->full[e]);
            myo_hold_map_compute(p, 0.5 * h, &c->half[e]);
            myo_hold_map_dh(p, h, &c->full_d1[e], &c->full_d2[e]);
            myo_hold_map_dh(p, 0.5 * h, &c->half_d1[e], &c->half_d2[e]);
        }
    }
}

/* Weight of the shortfall at node k: the trapezoid weight, normalised by the horizon, times a
 * discount exp(-t / discount_s) that makes an early shortfall cost more than a later one, so
 * that the optimum holds the load as long as it can instead of giving up early to save fatigue
 * for later. The discount time is the problem's own time scale: how long the static strategy
 * holds (measured: a discount relative to the horizon either gives up early on long horizons
 * or declares horizons just below the limit infeasible). */
static double node_weight(const struct myo_colloc *c, int k)
{
    double w = 0.0;
    if (k > 0)
        w += 0.5 * c->h[k - 1];
    if (k < c->intervals)
        w += 0.5 * c->h[k];
    return w / c->horizon_s * exp(-c->t[k] / c->discount_s);
}

/* the objective's integrand and a muscle's scaled moment term (model.c) */
static double integrand(const struct myo_colloc *c, int i, double ma, double mf, double d[2],
                        double dd[3])
{
    return myo_model_integrand(c->kind, c->p, &c->problem->muscles[i].recruitment, ma, mf, d, dd);
}

static double moment(const struct myo_colloc *c, int i, double ma, double mf, double d[2],
                     double dd[3])
{
    return myo_model_moment_term(&c->problem->muscles[i].recruitment, c->gain[i], ma, mf, d, dd);
}

static void mid_state(const struct myo_colloc *c, const double *x, int k, int i, double *ma,
                      double *mf)
{
    const struct myo_hold_map *m = &c->half[k * c->n + i];
    double s = x[is(c, k, i)] * c->ld[i];
    *ma = m->aa * x[ima(c, k, i)] + m->ac * s;
    *mf = m->fa * x[ima(c, k, i)] + m->ff * x[imf(c, k, i)] + m->fc * s;
}

/* Free final time: d(Ma_m, Mf_m)/dT, the half map's step being hd_k T / 2 */
static void mid_dt(const struct myo_colloc *c, const double *x, int k, int i, double pt[2])
{
    const struct myo_hold_map *m = &c->half_d1[k * c->n + i];
    double w = 0.5 * c->hd[k], s = x[is(c, k, i)] * c->ld[i];
    double ma0 = x[ima(c, k, i)], mf0 = x[imf(c, k, i)];
    pt[0] = w * (m->aa * ma0 + m->ac * s);
    pt[1] = w * (m->fa * ma0 + m->ff * mf0 + m->fc * s);
}

/* Jacobian of the midpoint state (Ma_m, Mf_m) with respect to (Ma_k, Mf_k, s_k) */
static void mid_jac(const struct myo_colloc *c, int k, int i, double j[2][3])
{
    const struct myo_hold_map *m = &c->half[k * c->n + i];
    j[0][0] = m->aa;
    j[0][1] = 0.0;
    j[0][2] = m->ac * c->ld[i];
    j[1][0] = m->fa;
    j[1][1] = m->ff;
    j[1][2] = m->fc * c->ld[i];
}

/* The stimulation limit rows. A muscle's excitation must stay at or below its max_excitation
 * U. Within interval k, u(t) = Ma(t) + C_k / L with C_k held and Ma(t) monotone (exponential
 * towards C_k / kf), so u is largest at an end of the interval. While C_k >= 0, u = Ma + s_k:
 * the two linear rows s_k + Ma_k <= U and s_k + Ma_k+1 <= U hold it over the whole interval.
 * While C_k < 0, u < Ma, and Ma <= U follows from the limit itself (at Ma = U the drive
 * cannot be positive, so Ma cannot rise above U; Ma_0 <= U is a bound): the rows hold there
 * anyway. So the rows and the bounds Ma_k <= U are exactly u(t) <= U for all t. They are
 * added only for the muscles with 0 < U < 1: at U = 1 the path rows already imply them, and at
 * U = 0 the bounds Ma_k = 0 leave C = 0 (the dynamics rows). */
static int cb_bounds(void *self, double *x_l, double *x_u, double *g_l, double *g_u)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    for (int k = 0; k <= N; k++) {
        for (int i = 0; i < n; i++) {
            /* fibre fractions are in [0, 1]; the bounds of s follow from the path rows */
            /* Ma <= u at its largest, so Ma <= max_excitation (1 unless limited) */
            x_l[ima(c, k, i)] = 0.0;
            x_u[ima(c, k, i)] = c->problem->muscles[i].max_excitation;
            x_l[imf(c, k, i)] = 0.0;
            x_u[imf(c, k, i)] = 1.0;
            if (k < N) {
                x_l[is(c, k, i)] = -2e19;
                x_u[is(c, k, i)] = 2e19;
            }
        }
    }
    const struct myo_initial_state *init = &c->problem->initial_state;
    for (int i = 0; i < n; i++) {
        if (init->kind == MYO_INITIAL_GIVEN) {
            /* the given state, exactly (Ipopt treats fixed variables as parameters) */
            x_l[ima(c, 0, i)] = x_u[ima(c, 0, i)] = init->ma[i];
            x_l[imf(c, 0, i)] = x_u[imf(c, 0, i)] = init->mf[i];
            continue;
        }
        x_l[imf(c, 0, i)] = x_u[imf(c, 0, i)] = 0.0; /* Mf(0) = 0 holding and from rest */
        if (init->kind == MYO_INITIAL_REST)
            x_l[ima(c, 0, i)] = x_u[ima(c, 0, i)] = 0.0;
    }
    if (c->shortfall)
        for (int k = 0; k <= N; k++)
            x_l[isig(c, k)] = 0.0, x_u[isig(c, k)] = 1.0;
    if (c->free_time)
        x_l[itime(c)] = c->t_fixed + c->t_min_frac * (c->t_ref - c->t_fixed),
        x_u[itime(c)] = c->t_max;
    int r = 0;
    for (int k = 0; k < N; k++) {
        for (int i = 0; i < n; i++) {
            g_l[r] = g_u[r] = 0.0, r++; /* Ma dynamics */
            g_l[r] = g_u[r] = 0.0, r++; /* Mf dynamics */
        }
        for (int i = 0; i < n; i++) {
            g_l[r] = -2e19, g_u[r] = 1.0, r++; /* s + Ma_k+1 + Mf_k+1 <= 1 */
            g_l[r] = 0.0, g_u[r] = 2e19, r++;  /* s + rho Ma_k+1 >= 0 */
        }
        for (int j = 0; j < c->n_lim; j++) {
            double umax = c->problem->muscles[c->lim[j]].max_excitation;
            g_l[r] = -2e19, g_u[r] = umax, r++; /* s + Ma_k <= max_excitation */
            g_l[r] = -2e19, g_u[r] = umax, r++; /* s + Ma_k+1 <= max_excitation */
        }
        if (!(k == 0 && c->skip_node0)) {
            g_l[r] = c->node_free[k] ? -2e19 : c->demand_node[k];
            g_u[r] = c->node_free[k] ? 2e19 : c->demand_node[k];
            r++;
        }
        if (c->use_mid) {
            /* the moment between nodes: a band, not an equality (see collocation.h), as a
             * fraction of the full demand (the rows are scaled by it), also during a ramp */
            g_l[r] = c->mid_lo[k];
            g_u[r] = c->mid_hi[k];
            r++;
        }
    }
    g_l[r] = c->node_free[N] ? -2e19 : c->demand_node[N];
    g_u[r] = c->node_free[N] ? 2e19 : c->demand_node[N];
    return 0;
}

static int cb_f(void *self, const double *x, double *f)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    double d[2], dd[3], sum = 0.0;
    refresh(c, x);
    if (c->shortfall)
        for (int k = 0; k <= N; k++)
            sum += node_weight(c, k) * x[isig(c, k)];
    if (c->free_time)
        sum -= x[itime(c)] / c->t_ref; /* the longest hold; the regularization on the grid of
                                          t_ref */
    for (int k = 0; k < N; k++) {
        double h = c->h[k];
        for (int i = 0; i < n; i++) {
            double ma, mf;
            mid_state(c, x, k, i, &ma, &mf);
            double s = x[is(c, k, i)];
            sum += c->reg * h * s * s;
            if (c->shortfall || c->free_time)
                continue;
            /* Simpson: h/6 (f_k + 4 f_mid + f_k+1) */
            sum += h / 6.0 *
                   (integrand(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd) +
                    4.0 * integrand(c, i, ma, mf, d, dd) +
                    integrand(c, i, x[ima(c, k + 1, i)], x[imf(c, k + 1, i)], d, dd));
        }
    }
    *f = sum;
    return isfinite(sum) ? 0 : 1;
}

static int cb_grad_f(void *self, const double *x, double *grad)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    memset(grad, 0, sizeof(double) * (size_t)c->inner.n);
    double d[2], dd[3], jm[2][3];
    refresh(c, x);
    if (c->shortfall)
        for (int k = 0; k <= N; k++)
            grad[isig(c, k)] = node_weight(c, k);
    if (c->free_time)
        grad[itime(c)] = -1.0 / c->t_ref;
    for (int k = 0; k < N; k++) {
        double h = c->h[k];
        for (int i = 0; i < n; i++) {
            grad[is(c, k, i)] += 2.0 * c->reg * h * x[is(c, k, i)];
            if (c->shortfall || c->free_time)
                continue;
            integrand(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd);
            grad[ima(c, k, i)] += h / 6.0 * d[0];
            grad[imf(c, k, i)] += h / 6.0 * d[1];
            integrand(c, i, x[ima(c, k + 1, i)], x[imf(c, k + 1, i)], d, dd);
            grad[ima(c, k + 1, i)] += h / 6.0 * d[0];
            grad[imf(c, k + 1, i)] += h / 6.0 * d[1];
            double ma, mf;
            mid_state(c, x, k, i, &ma, &mf);
            integrand(c, i, ma, mf, d, dd);
            mid_jac(c, k, i, jm);
            double w = 4.0 * h / 6.0;
            grad[ima(c, k, i)] += w * (d[0] * jm[0][0] + d[1] * jm[1][0]);
            grad[imf(c, k, i)] += w * (d[1] * jm[1][1]);
            grad[is(c, k, i)] += w * (d[0] * jm[0][2] + d[1] * jm[1][2]);
        }
    }
    return 0;
}

static int cb_g(void *self, const double *x, double *g)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals, r = 0;
    double d[2], dd[3];
    refresh(c, x);
    for (int k = 0; k < N; k++) {
        for (int i = 0; i < n; i++) {
            const struct myo_hold_map *m = &c->full[k * n + i];
            double s = x[is(c, k, i)], cs = s * c->ld[i];
            g[r++] = x[ima(c, k + 1, i)] - m->aa * x[ima(c, k, i)] - m->ac * cs;
            g[r++] = x[imf(c, k + 1, i)] - m->fa * x[ima(c, k, i)] - m->ff * x[imf(c, k, i)] -
                     m->fc * cs;
        }
        for (int i = 0; i < n; i++) {
            double s = x[is(c, k, i)];
            g[r++] = s + x[ima(c, k + 1, i)] + x[imf(c, k + 1, i)];
            g[r++] = s + c->rho[i] * x[ima(c, k + 1, i)];
        }
        for (int j = 0; j < c->n_lim; j++) {
            int i = c->lim[j];
            g[r++] = x[is(c, k, i)] + x[ima(c, k, i)];
            g[r++] = x[is(c, k, i)] + x[ima(c, k + 1, i)];
        }
        if (!(k == 0 && c->skip_node0)) {
            double sum = c->shortfall ? x[isig(c, k)] : 0.0;
            for (int i = 0; i < n; i++)
                sum += moment(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd);
            g[r++] = sum;
        }
        if (c->use_mid) {
            double sum = 0.0;
            for (int i = 0; i < n; i++) {
                double ma, mf;
                mid_state(c, x, k, i, &ma, &mf);
                sum += moment(c, i, ma, mf, d, dd);
            }
            g[r++] = sum;
        }
    }
    double sum = c->shortfall ? x[isig(c, N)] : 0.0;
    for (int i = 0; i < n; i++)
        sum += moment(c, i, x[ima(c, N, i)], x[imf(c, N, i)], d, dd);
    g[r] = sum;
    return 0;
}

/* The Jacobian is written in one fixed order, by structure and by values alike. */
static void jac_walk(const struct myo_colloc *c, const double *x, int *row, int *col, double *val)
{
    int n = c->n, N = c->intervals, r = 0, e = 0;
    double d[2] = {0.0, 0.0}, dd[3], jm[2][3] = {{0.0}};
#define PUT(cc, vv)                                                                                \
    do {                                                                                           \
        if (row != NULL) {                                                                         \
            row[e] = r;                                                                            \
            col[e] = (cc);                                                                         \
        } else {                                                                                   \
            val[e] = (vv);                                                                         \
        }                                                                                          \
        e++;                                                                                       \
    } while (0)
    for (int k = 0; k < N; k++) {
        for (int i = 0; i < n; i++) {
            const struct myo_hold_map *m = &c->full[k * n + i];
            PUT(ima(c, k + 1, i), 1.0);
            PUT(ima(c, k, i), -m->aa);
            PUT(is(c, k, i), -m->ac * c->ld[i]);
            /* free final time: d/dT = d/dh hd_k */
            double ta = 0.0, tf = 0.0;
            if (c->free_time && val != NULL) {
                const struct myo_hold_map *d1 = &c->full_d1[k * n + i];
                double ma0 = x[ima(c, k, i)], mf0 = x[imf(c, k, i)];
                double cs = x[is(c, k, i)] * c->ld[i];
                ta = -c->hd[k] * (d1->aa * ma0 + d1->ac * cs);
                tf = -c->hd[k] * (d1->fa * ma0 + d1->ff * mf0 + d1->fc * cs);
            }
            if (c->free_time)
                PUT(itime(c), ta);
            r++;
            PUT(imf(c, k + 1, i), 1.0);
            PUT(ima(c, k, i), -m->fa);
            PUT(imf(c, k, i), -m->ff);
            PUT(is(c, k, i), -m->fc * c->ld[i]);
            if (c->free_time)
                PUT(itime(c), tf);
            r++;
        }
        for (int i = 0; i < n; i++) {
            PUT(is(c, k, i), 1.0);
            PUT(ima(c, k + 1, i), 1.0);
            PUT(imf(c, k + 1, i), 1.0);
            r++;
            PUT(is(c, k, i), 1.0);
            PUT(ima(c, k + 1, i), c->rho[i]);
            r++;
        }
        for (int j = 0; j < c->n_lim; j++) {
            int i = c->lim[j];
            PUT(is(c, k, i), 1.0);
            PUT(ima(c, k, i), 1.0);
            r++;
            PUT(is(c, k, i), 1.0);
            PUT(ima(c, k + 1, i), 1.0);
            r++;
        }
        if (!(k == 0 && c->skip_node0)) {
            for (int i = 0; i < n; i++) {
                if (val != NULL)
                    moment(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd);
                PUT(ima(c, k, i), d[0]);
                PUT(imf(c, k, i), d[1]);
            }
            if (c->shortfall)
                PUT(isig(c, k), 1.0);
            r++;
        }
        if (c->use_mid) {
            double dt = 0.0;
            for (int i = 0; i < n; i++) {
                if (val != NULL) {
                    double ma, mf;
                    mid_state(c, x, k, i, &ma, &mf);
                    moment(c, i, ma, mf, d, dd);
                    mid_jac(c, k, i, jm);
                    if (c->free_time) {
                        double pt[2];
                        mid_dt(c, x, k, i, pt);
                        dt += d[0] * pt[0] + d[1] * pt[1];
                    }
                }
                PUT(ima(c, k, i), d[0] * jm[0][0] + d[1] * jm[1][0]);
                PUT(imf(c, k, i), d[1] * jm[1][1]);
                PUT(is(c, k, i), d[0] * jm[0][2] + d[1] * jm[1][2]);
            }
            if (c->free_time)
                PUT(itime(c), dt);
            r++;
        }
    }
    for (int i = 0; i < n; i++) {
        if (val != NULL)
            moment(c, i, x[ima(c, N, i)], x[imf(c, N, i)], d, dd);
        PUT(ima(c, N, i), d[0]);
        PUT(imf(c, N, i), d[1]);
    }
    if (c->shortfall)
        PUT(isig(c, N), 1.0);
#undef PUT
}

static int cb_jac_structure(void *self, int *row, int *col)
{
    jac_walk(self, NULL, row, col, NULL);
    return 0;
}

static int cb_jac_values(void *self, const double *x, double *values)
{
    refresh(self, x);
    jac_walk(self, x, NULL, NULL, values);
    return 0;
}

/* Hessian: per interval k < N and muscle i, the lower triangle of the block (Ma_k, Mf_k, s_k)
 * in the order (Ma,Ma) (Mf,Ma) (Mf,Mf) (s,Ma) (s,Mf) (s,s); at node N the (Ma, Mf) block. */
static int hess_base(const struct myo_colloc *c, int k, int i)
{
    if (k == c->intervals)
        return c->intervals * c->n * 6 + 3 * i;
    return (k * c->n + i) * 6;
}

/* free final time: (T, Ma_k), (T, Mf_k), (T, s_k) of interval k < N and muscle i, then (T, T) */
static int hess_time_base(const struct myo_colloc *c, int k, int i)
{
    int base = c->intervals * c->n * 6 + 3 * c->n; /* after the blocks of hess_base() */
    return base + 3 * (k < c->intervals ? k * c->n + i : c->intervals * c->n);
}

static int cb_hess_structure(void *self, int *row, int *col)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    if (c->free_time) {
        int t = itime(c);
        for (int k = 0; k < N; k++) {
            for (int i = 0; i < n; i++) {
                int e = hess_time_base(c, k, i);
                row[e] = t, col[e] = ima(c, k, i);
                row[e + 1] = t, col[e + 1] = imf(c, k, i);
                row[e + 2] = t, col[e + 2] = is(c, k, i);
            }
        }
        int e = hess_time_base(c, N, 0);
        row[e] = t, col[e] = t;
    }
    for (int k = 0; k <= N; k++) {
        for (int i = 0; i < n; i++) {
            int e = hess_base(c, k, i);
            int a = ima(c, k, i), f = imf(c, k, i);
            row[e] = a, col[e] = a;
            row[e + 1] = f, col[e + 1] = a;
            row[e + 2] = f, col[e + 2] = f;
            if (k < N) {
                int s = is(c, k, i);
                row[e + 3] = s, col[e + 3] = a;
                row[e + 4] = s, col[e + 4] = f;
                row[e + 5] = s, col[e + 5] = s;
            }
        }
    }
    return 0;
}

/* adds the 2x2 (Ma, Mf) second derivative dd (aa, fa, ff) at a node block */
static void add_node(double *v, double w, const double dd[3])
{
    v[0] += w * dd[0];
    v[1] += w * dd[1];
    v[2] += w * dd[2];
}

/* adds J^T H J, H the 2x2 (aa, fa, ff), J the midpoint Jacobian, to the 3x3 block */
static void add_mid(double *v, double w, const double dd[3], double j[2][3])
{
    double hm[2][2] = {{dd[0], dd[1]}, {dd[1], dd[2]}};
    static const int pr[6] = {0, 1, 1, 2, 2, 2}, pc[6] = {0, 0, 1, 0, 1, 2};
    for (int e = 0; e < 6; e++) {
        double sum = 0.0;
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++)
                sum += j[a][pr[e]] * hm[a][b] * j[b][pc[e]];
        v[e] += w * sum;
    }
}

/* Free final time: the T terms of the dynamics rows of interval k (multipliers lam: Ma, Mf of
 * each muscle), whose coefficients are the maps at h_k = hd_k T. */
static void hess_time_dynamics(const struct myo_colloc *c, const double *x, int k,
                               const double *lam, double *v)
{
    double hd = c->hd[k];
    for (int i = 0; i < c->n; i++) {
        const struct myo_hold_map *d1 = &c->full_d1[k * c->n + i], *d2 = &c->full_d2[k * c->n + i];
        double ma0 = x[ima(c, k, i)], mf0 = x[imf(c, k, i)], ld = c->ld[i];
        double cs = x[is(c, k, i)] * ld, la = lam[2 * i], lf = lam[2 * i + 1];
        double *vt = v + hess_time_base(c, k, i);
        vt[0] += -hd * (la * d1->aa + lf * d1->fa);
        vt[1] += -hd * lf * d1->ff;
        vt[2] += -hd * ld * (la * d1->ac + lf * d1->fc);
        v[hess_time_base(c, c->intervals, 0)] +=
            -hd * hd *
            (la * (d2->aa * ma0 + d2->ac * cs) + lf * (d2->fa * ma0 + d2->ff * mf0 + d2->fc * cs));
    }
}

/* Free final time: the T terms of the midpoint row of interval k for muscle i (multiplier lm),
 * d and dd the moment's derivatives at the midpoint state, jm its Jacobian in the states:
 * J' Hm J with the T column of J, and the first derivatives times the second of the state. */
static void hess_time_mid(const struct myo_colloc *c, const double *x, int k, int i, double lm,
                          const double d[2], const double dd[3], double jm[2][3], double *v)
{
    const struct myo_hold_map *d1 = &c->half_d1[k * c->n + i], *d2 = &c->half_d2[k * c->n + i];
    double w = 0.5 * c->hd[k], ld = c->ld[i];
    double ma0 = x[ima(c, k, i)], mf0 = x[imf(c, k, i)], cs = x[is(c, k, i)] * ld;
    double pt[2];
    mid_dt(c, x, k, i, pt);
    /* Hm pt */
    double ha = dd[0] * pt[0] + dd[1] * pt[1], hf = dd[1] * pt[0] + dd[2] * pt[1];
    double *vt = v + hess_time_base(c, k, i);
    vt[0] += lm * (ha * jm[0][0] + hf * jm[1][0] + w * (d[0] * d1->aa + d[1] * d1->fa));
    vt[1] += lm * (hf * jm[1][1] + w * d[1] * d1->ff);
    vt[2] += lm * (ha * jm[0][2] + hf * jm[1][2] + w * ld * (d[0] * d1->ac + d[1] * d1->fc));
    v[hess_time_base(c, c->intervals, 0)] +=
        lm * (pt[0] * ha + pt[1] * hf +
              w * w *
                  (d[0] * (d2->aa * ma0 + d2->ac * cs) +
                   d[1] * (d2->fa * ma0 + d2->ff * mf0 + d2->fc * cs)));
}

static int cb_hess_values(void *self, const double *x, double sigma, const double *lambda,
                          double *v)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    memset(v, 0, sizeof(double) * (size_t)c->inner.nnz_hess);
    double d[2], dd[3], jm[2][3];
    int r = 0;
    refresh(c, x);
    for (int k = 0; k < N; k++) {
        double h = c->h[k];
        if (c->free_time)
            hess_time_dynamics(c, x, k, lambda + r, v);
        r += 4 * n + 2 * c->n_lim; /* dynamics, path and limit rows are linear (in the states) */
        for (int i = 0; i < n; i++) {
            double *vk = v + hess_base(c, k, i), *vk1 = v + hess_base(c, k + 1, i);
            vk[5] += sigma * 2.0 * c->reg * h;
            if (c->shortfall || c->free_time)
                continue;
            integrand(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd);
            add_node(vk, sigma * h / 6.0, dd);
            integrand(c, i, x[ima(c, k + 1, i)], x[imf(c, k + 1, i)], d, dd);
            add_node(vk1, sigma * h / 6.0, dd);
            double ma, mf;
            mid_state(c, x, k, i, &ma, &mf);
            mid_jac(c, k, i, jm);
            integrand(c, i, ma, mf, d, dd);
            add_mid(vk, sigma * 4.0 * h / 6.0, dd, jm);
        }
        if (!(k == 0 && c->skip_node0)) {
            for (int i = 0; i < n; i++) {
                moment(c, i, x[ima(c, k, i)], x[imf(c, k, i)], d, dd);
                add_node(v + hess_base(c, k, i), lambda[r], dd);
            }
            r++;
        }
        if (c->use_mid) {
            for (int i = 0; i < n; i++) {
                double ma, mf;
                mid_state(c, x, k, i, &ma, &mf);
                mid_jac(c, k, i, jm);
                moment(c, i, ma, mf, d, dd);
                add_mid(v + hess_base(c, k, i), lambda[r], dd, jm);
                if (c->free_time)
                    hess_time_mid(c, x, k, i, lambda[r], d, dd, jm, v);
            }
            r++;
        }
    }
    for (int i = 0; i < n; i++) {
        moment(c, i, x[ima(c, N, i)], x[imf(c, N, i)], d, dd);
        add_node(v + hess_base(c, N, i), lambda[r], dd);
    }
    return 0;
}

/* ---- the reparametrization the optimizer sees ----
 *
 * The path rows -rho Ma_k+1 <= s_k <= 1 - Ma_k+1 - Mf_k+1 become simple bounds by a linear
 * change of variables, block by block at the same indices: y keeps Ma_k, and in place of Mf_k
 * (k >= 1) and s_k holds the two distances to eq. (7)'s branches,
 *   sigma1_k = 1 - Ma_k - Mf_k - s_k-1 >= 0   (room under "recruit all", Mr - s)
 *   sigma2_k = s_k + rho Ma_k+1        >= 0   (room above "relax at Lr")
 * so Mf_k = 1 - (1 - rho) Ma_k - sigma1_k - sigma2_k-1 and s_k = sigma2_k - rho Ma_k+1. Ipopt
 * gives every inequality row a slack and a multiplier row in its KKT system; as bounds the 2n
 * path rows per interval cost nothing there, which makes each factorization cheaper (measured:
 * docs/performance.md). The x-space callbacks above stay as they are (they are the
 * transcription); these pull their values and derivatives back through x = T y + x_off. */

static void push_t(struct myo_colloc *c, int out, int in, double coef)
{
    struct pull *t = &c->tmap[c->n_tmap++];
    t->out = out, t->in = in, t->coef = coef;
}

static void build_tmap(struct myo_colloc *c)
{
    int n = c->n, N = c->intervals;
    c->n_tmap = 0;
    for (int j = 0; j < c->inner.n; j++)
        c->x_off[j] = 0.0;
    for (int k = 0; k <= N; k++) {
        for (int i = 0; i < n; i++) {
            push_t(c, ima(c, k, i), ima(c, k, i), 1.0);
            if (k == 0) {
                push_t(c, imf(c, 0, i), imf(c, 0, i), 1.0);
            } else {
                c->x_off[imf(c, k, i)] = 1.0;
                push_t(c, imf(c, k, i), ima(c, k, i), -(1.0 - c->rho[i]));
                push_t(c, imf(c, k, i), imf(c, k, i), -1.0);
                push_t(c, imf(c, k, i), is(c, k - 1, i), -1.0);
            }
            if (k < N) {
                push_t(c, is(c, k, i), is(c, k, i), 1.0);
                push_t(c, is(c, k, i), ima(c, k + 1, i), -c->rho[i]);
            }
        }
    }
    for (int j = c->n_base; j < c->inner.n; j++)
        push_t(c, j, j, 1.0); /* shortfall slacks, or the free final time */
}

static int cmp_pull_key(const void *a, const void *b)
{
    const long *x = a, *y = b;
    return x[0] < y[0] ? -1 : x[0] > y[0];
}

/* Given contributions (key, in, coef) with key = row * ny + col of the outer matrix, sorts
 * them, numbers the distinct keys (the outer structure) and stores the pulls. */
static int finish_pulls(long (*terms)[3], const double *coefs, int count, long ny,
                        struct pull **pulls, int **rows, int **cols, int *nnz)
{
    /* terms[e] = {key, in, index into coefs}; sort by key */
    qsort(terms, (size_t)count, sizeof terms[0], cmp_pull_key);
    int distinct = 0;
    for (int e = 0; e < count; e++)
        if (e == 0 || terms[e][0] != terms[e - 1][0])
            distinct++;
    *pulls = malloc(sizeof(struct pull) * (size_t)(count > 0 ? count : 1));
    *rows = malloc(sizeof(int) * (size_t)(distinct > 0 ? distinct : 1));
    *cols = malloc(sizeof(int) * (size_t)(distinct > 0 ? distinct : 1));
    if (*pulls == NULL || *rows == NULL || *cols == NULL)
        return -1;
    int o = -1;
    for (int e = 0; e < count; e++) {
        if (e == 0 || terms[e][0] != terms[e - 1][0]) {
            o++;
            (*rows)[o] = (int)(terms[e][0] / ny);
            (*cols)[o] = (int)(terms[e][0] % ny);
        }
        (*pulls)[e].in = (int)terms[e][1];
        (*pulls)[e].out = o;
        (*pulls)[e].coef = coefs[terms[e][2]];
    }
    *nnz = distinct;
    return 0;
}

/* tmap entries of inner variable j: tmap is grouped by out in build order */
static void tmap_index(const struct myo_colloc *c, int *first, int *count)
{
    for (int j = 0; j < c->inner.n; j++)
        count[j] = 0, first[j] = -1;
    for (int e = 0; e < c->n_tmap; e++) {
        int j = c->tmap[e].out;
        if (first[j] < 0)
            first[j] = e;
        count[j]++;
    }
}

static int reparametrize(struct myo_colloc *c)
{
    int n = c->n, N = c->intervals, nx = c->inner.n, mx = c->inner.m;
    int rc = -1;
    long(*terms)[3] = NULL;
    double *coefs = NULL;
    int *irow = NULL, *icol = NULL, *first = NULL, *count = NULL;
    c->tmap = malloc(sizeof(struct pull) * (size_t)(5 * nx + 1));
    c->x_off = malloc(sizeof(double) * (size_t)nx);
    c->keep = malloc(sizeof(int) * (size_t)mx);
    c->xb = malloc(sizeof(double) * (size_t)nx);
    c->gb = malloc(sizeof(double) * (size_t)mx);
    c->lb = calloc((size_t)mx, sizeof(double));
    first = malloc(sizeof(int) * (size_t)nx);
    count = malloc(sizeof(int) * (size_t)nx);
    int nnz_in = c->inner.nnz_jac > c->inner.nnz_hess ? c->inner.nnz_jac : c->inner.nnz_hess;
    c->vb = malloc(sizeof(double) * (size_t)(nnz_in > nx ? nnz_in : nx));
    irow = malloc(sizeof(int) * (size_t)nnz_in);
    icol = malloc(sizeof(int) * (size_t)nnz_in);
    /* every inner entry pulls through at most 3 x 3 map terms (Hessian: both orders) */
    terms = malloc(sizeof terms[0] * (size_t)nnz_in * 18);
    coefs = malloc(sizeof(double) * (size_t)nnz_in * 18);
    if (c->tmap == NULL || c->x_off == NULL || c->keep == NULL || c->xb == NULL || c->gb == NULL ||
        c->lb == NULL || c->vb == NULL || irow == NULL || icol == NULL || terms == NULL ||
        coefs == NULL || first == NULL || count == NULL)
        goto done;
    build_tmap(c);
    tmap_index(c, first, count);

    /* rows: drop the 2n path rows of every interval (they are the bounds sigma >= 0) */
    int r = 0, m = 0;
    for (int k = 0; k < N; k++) {
        for (int j = 0; j < 2 * n; j++)
            c->keep[m++] = r++;
        r += 2 * n;
        int rest = 2 * c->n_lim + (k == 0 && c->skip_node0 ? 0 : 1) + (c->use_mid ? 1 : 0);
        for (int j = 0; j < rest; j++)
            c->keep[m++] = r++;
    }
    c->keep[m++] = r++;
    if (r != mx)
        goto done;
    int *outer_of = malloc(sizeof(int) * (size_t)mx);
    if (outer_of == NULL)
        goto done;
    for (int j = 0; j < mx; j++)
        outer_of[j] = -1;
    for (int j = 0; j < m; j++)
        outer_of[c->keep[j]] = j;

    /* Jacobian: J_y = J_x T on the kept rows */
    c->inner.jac_structure(c, irow, icol);
    int t = 0;
    for (int e = 0; e < c->inner.nnz_jac; e++) {
        int ro = outer_of[irow[e]];
        if (ro < 0)
            continue;
        int j = icol[e];
        for (int q = first[j]; q < first[j] + count[j]; q++) {
            terms[t][0] = (long)ro * nx + c->tmap[q].in;
            terms[t][1] = e;
            terms[t][2] = t;
            coefs[t] = c->tmap[q].coef;
            t++;
        }
    }
    free(outer_of);
    if (finish_pulls(terms, coefs, t, nx, &c->jac_pull, &c->jac_row, &c->jac_col,
                     &c->nlp.nnz_jac) != 0)
        goto done;
    c->n_jac_pull = t;

    /* Hessian: H_y = T' H_x T, lower triangle; every ordered pair (a, b) of the full H_x */
    c->inner.hess_structure(c, irow, icol);
    t = 0;
    for (int e = 0; e < c->inner.nnz_hess; e++) {
        for (int pass = 0; pass < (irow[e] == icol[e] ? 1 : 2); pass++) {
            int a = pass == 0 ? irow[e] : icol[e], b = pass == 0 ? icol[e] : irow[e];
            for (int qa = first[a]; qa < first[a] + count[a]; qa++) {
                for (int qb = first[b]; qb < first[b] + count[b]; qb++) {
                    int p = c->tmap[qa].in, q = c->tmap[qb].in;
                    if (p < q)
                        continue;
                    terms[t][0] = (long)p * nx + q;
                    terms[t][1] = e;
                    terms[t][2] = t;
                    coefs[t] = c->tmap[qa].coef * c->tmap[qb].coef;
                    t++;
                }
            }
        }
    }
    if (finish_pulls(terms, coefs, t, nx, &c->hess_pull, &c->hess_row, &c->hess_col,
                     &c->nlp.nnz_hess) != 0)
        goto done;
    c->n_hess_pull = t;
    c->nlp.n = nx;
    c->nlp.m = m;
    rc = 0;
done:
    free(terms);
    free(coefs);
    free(irow);
    free(icol);
    free(first);
    free(count);
    return rc;
}

/* x = T y + x_off */
static void to_x(const struct myo_colloc *c, const double *y, double *x)
{
    memcpy(x, c->x_off, sizeof(double) * (size_t)c->inner.n);
    for (int e = 0; e < c->n_tmap; e++)
        x[c->tmap[e].out] += c->tmap[e].coef * y[c->tmap[e].in];
}

static int outer_bounds(void *self, double *y_l, double *y_u, double *g_l, double *g_u)
{
    struct myo_colloc *c = self;
    int n = c->n, N = c->intervals;
    double *xl = c->xb, *xu = c->vb;
    double *gl = c->gb, *gu = c->lb;
    if (c->inner.bounds(c, xl, xu, gl, gu) != 0)
        return 1;
    for (int j = 0; j < c->nlp.m; j++)
        g_l[j] = gl[c->keep[j]], g_u[j] = gu[c->keep[j]];
    for (int j = 0; j < c->inner.n; j++)
        y_l[j] = xl[j], y_u[j] = xu[j];
    for (int k = 0; k <= N; k++) {
        for (int i = 0; i < n; i++) {
            if (k > 0)
                y_l[imf(c, k, i)] = 0.0, y_u[imf(c, k, i)] = 2e19;
            if (k < N)
                y_l[is(c, k, i)] = 0.0, y_u[is(c, k, i)] = 2e19;
        }
    }
    memset(c->lb, 0, sizeof(double) * (size_t)c->inner.m);
    return 0;
}

static int outer_f(void *self, const double *y, double *f)
{
    struct myo_colloc *c = self;
    to_x(c, y, c->xb);
    return c->inner.eval_f(c, c->xb, f);
}

static int outer_grad_f(void *self, const double *y, double *grad)
{
    struct myo_colloc *c = self;
    to_x(c, y, c->xb);
    double *gx = c->vb;
    int rc = c->inner.eval_grad_f(c, c->xb, gx);
    memset(grad, 0, sizeof(double) * (size_t)c->nlp.n);
    for (int e = 0; e < c->n_tmap; e++)
        grad[c->tmap[e].in] += c->tmap[e].coef * gx[c->tmap[e].out];
    return rc;
}

static int outer_g(void *self, const double *y, double *g)
{
    struct myo_colloc *c = self;
    to_x(c, y, c->xb);
    int rc = c->inner.eval_g(c, c->xb, c->gb);
    for (int j = 0; j < c->nlp.m; j++)
        g[j] = c->gb[c->keep[j]];
    return rc;
}

static int outer_jac_structure(void *self, int *row, int *col)
{
    struct myo_colloc *c = self;
    memcpy(row, c->jac_row, sizeof(int) * (size_t)c->nlp.nnz_jac);
    memcpy(col, c->jac_col, sizeof(int) * (size_t)c->nlp.nnz_jac);
    return 0;
}

static int outer_jac_values(void *self, const double *y, double *values)
{
    struct myo_colloc *c = self;
    to_x(c, y, c->xb);
    int rc = c->inner.jac_values(c, c->xb, c->vb);
    memset(values, 0, sizeof(double) * (size_t)c->nlp.nnz_jac);
    for (int e = 0; e < c->n_jac_pull; e++)
        values[c->jac_pull[e].out] += c->jac_pull[e].coef * c->vb[c->jac_pull[e].in];
    return rc;
}

static int outer_hess_structure(void *self, int *row, int *col)
{
    struct myo_colloc *c = self;
    memcpy(row, c->hess_row, sizeof(int) * (size_t)c->nlp.nnz_hess);
    memcpy(col, c->hess_col, sizeof(int) * (size_t)c->nlp.nnz_hess);
    return 0;
}

static int outer_hess_values(void *self, const double *y, double sigma, const double *lambda,
                             double *values)
{
    struct myo_colloc *c = self;
    to_x(c, y, c->xb);
    for (int j = 0; j < c->nlp.m; j++)
        c->lb[c->keep[j]] = lambda[j]; /* the dropped rows are linear: multiplier 0 */
    int rc = c->inner.hess_values(c, c->xb, sigma, c->lb, c->vb);
    memset(values, 0, sizeof(double) * (size_t)c->nlp.nnz_hess);
    for (int e = 0; e < c->n_hess_pull; e++)
        values[c->hess_pull[e].out] += c->hess_pull[e].coef * c->vb[c->hess_pull[e].in];
    return rc;
}

static enum myo_status colloc_new(const struct myo_problem *problem, const struct myo_traj *grid,
                                  double shortfall_discount_s, bool midpoint_band, double t_max,
                                  double t_fixed, struct myo_colloc **out, struct myo_error *err)
{
    bool shortfall = shortfall_discount_s > 0.0;
    int n = problem->n_muscles, N = grid->intervals;
    struct myo_colloc *c = calloc(1, sizeof *c);
    if (c == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the transcription");
    c->problem = problem;
    c->n = n;
    c->intervals = N;
    c->p = problem->objective.exponent;
    c->kind = problem->objective.kind;
    c->reg = problem->objective.regularization;
    c->shortfall = shortfall;
    c->discount_s = shortfall_discount_s;
    c->free_time = t_max > 0.0;
    c->t_ref = grid->t[N];
    c->t_max = t_max;
    /* from rest or a given state the ramp keeps its length: its nodes are the first ones of
     * the grid (myo_traj_problem_grid) and only the intervals after it scale with T */
    if (problem->initial_state.kind != MYO_INITIAL_HOLDING &&
        problem->initial_state.ramp_s < c->t_ref)
        c->t_fixed = problem->initial_state.ramp_s;
    c->t_min_frac = 0.05;
    if (t_fixed >= 0.0)
        c->t_fixed = t_fixed; /* a task profile: the grid before the last phase held */
    c->t = grid->t;
    c->horizon_s = problem->horizon_s;
    c->use_mid = n >= 2 && !shortfall && midpoint_band;
    c->has_band = n >= 2 && !shortfall;
    c->mid_band = problem->solver.moment_band;
    /* from rest or a given state the state at t = 0 is fixed: its moment row would be a
     * constant (0 = 0 from rest) */
    c->skip_node0 = problem->initial_state.kind == MYO_INITIAL_REST ||
                    problem->initial_state.kind == MYO_INITIAL_GIVEN;
    c->h = malloc(sizeof(double) * (size_t)N);
    c->full = malloc(sizeof(struct myo_hold_map) * (size_t)N * (size_t)n);
    c->half = malloc(sizeof(struct myo_hold_map) * (size_t)N * (size_t)n);
    c->demand_node = malloc(sizeof(double) * ((size_t)N + 1));
    c->demand_mid = malloc(sizeof(double) * (size_t)N);
    c->mid_lo = malloc(sizeof(double) * (size_t)N);
    c->mid_hi = malloc(sizeof(double) * (size_t)N);
    c->node_free = calloc((size_t)N + 1, 1);
    if (c->free_time) {
        size_t maps = sizeof(struct myo_hold_map) * (size_t)N * (size_t)n;
        c->hd = malloc(sizeof(double) * (size_t)N);
        c->full_d1 = malloc(maps);
        c->full_d2 = malloc(maps);
        c->half_d1 = malloc(maps);
        c->half_d2 = malloc(maps);
    }
    bool lost = c->free_time && (c->hd == NULL || c->full_d1 == NULL || c->full_d2 == NULL ||
                                 c->half_d1 == NULL || c->half_d2 == NULL);
    if (lost || c->h == NULL || c->full == NULL || c->half == NULL || c->demand_node == NULL ||
        c->demand_mid == NULL || c->mid_lo == NULL || c->mid_hi == NULL || c->node_free == NULL) {
        myo_colloc_free(c);
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for a %d-interval transcription", N);
    }
    double dref = myo_model_demand_nm(&problem->load);
    for (int i = 0; i < n; i++) {
        const struct myo_muscle *m = &problem->muscles[i];
        c->gain[i] = myo_model_moment_gain(m) / dref;
        c->ld[i] = m->fatigue.ld;
        c->rho[i] = m->fatigue.lr / m->fatigue.ld;
        /* a muscle that is not stimulated (0) needs no rows: Ma = 0 at every node (bounds)
         * makes the dynamics rows force C = 0, so u = 0 */
        if (m->max_excitation > 0.0 && m->max_excitation < 1.0)
            c->lim[c->n_lim++] = i;
    }
    /* a task profile (docs/model.md, "Task profiles"): the grid has a node at every load step
     * and transition end (myo_traj_problem_grid); a node holds the demand of the phase that
     * ends there unless that is a rest (myo_demand_at), a rest's rows are free, a transition's
     * midpoints lie between its two demands, and the band is relative to the phase's demand */
    bool profile = problem->profile.n_phases > 0;
    for (int k = 0; k <= N; k++) {
        c->demand_node[k] = myo_demand_at(problem, grid->t[k]) / dref;
        c->node_free[k] = profile && !(c->demand_node[k] > 0.0);
    }
    for (int k = 0; k < N; k++) {
        c->h[k] = grid->t[k + 1] - grid->t[k];
        if (c->free_time)
            c->hd[k] = grid->t[k + 1] <= c->t_fixed ? 0.0 : c->h[k] / (c->t_ref - c->t_fixed);
        c->demand_mid[k] = myo_demand_at(problem, grid->t[k] + 0.5 * c->h[k]) / dref;
        c->mid_lo[k] = c->demand_mid[k] - c->mid_band;
        c->mid_hi[k] = c->demand_mid[k] + c->mid_band;
        double lo, hi, ref;
        if (profile && !myo_demand_range(problem, grid->t[k], grid->t[k + 1], &lo, &hi, &ref)) {
            c->mid_lo[k] = -2e19, c->mid_hi[k] = 2e19;
        } else if (profile) {
            /* written so that a phase of the load's own weight gives the very bounds above */
            c->mid_lo[k] = lo / dref - c->mid_band * (ref / dref);
            c->mid_hi[k] = hi / dref + c->mid_band * (ref / dref);
        }
        for (int i = 0; i < n; i++) {
            myo_hold_map_compute(&problem->muscles[i].fatigue, c->h[k], &c->full[k * n + i]);
            myo_hold_map_compute(&problem->muscles[i].fatigue, 0.5 * c->h[k], &c->half[k * n + i]);
        }
    }
    c->rows_per_interval = 4 * n + 2 * c->n_lim + (c->use_mid ? 1 : 0) + 1;
    c->n_base = 3 * n * N + 2 * n;
    c->inner.n = c->n_base + (shortfall ? N + 1 : 0) + (c->free_time ? 1 : 0);
    c->inner.m = N * c->rows_per_interval + 1 - (c->skip_node0 ? 1 : 0);
    c->inner.nnz_jac = N * (12 * n + 2 * n + 4 * c->n_lim + (c->use_mid ? 3 * n : 0)) -
                       (c->skip_node0 ? 2 * n : 0) + 2 * n +
                       (shortfall ? N + 1 - (c->skip_node0 ? 1 : 0) : 0) +
                       (c->free_time ? N * (2 * n + (c->use_mid ? 1 : 0)) : 0);
    c->inner.nnz_hess = N * n * 6 + 3 * n + (c->free_time ? 3 * n * N + 1 : 0);
    c->inner.self = c;
    c->inner.bounds = cb_bounds;
    c->inner.eval_f = cb_f;
    c->inner.eval_grad_f = cb_grad_f;
    c->inner.eval_g = cb_g;
    c->inner.jac_structure = cb_jac_structure;
    c->inner.jac_values = cb_jac_values;
    c->inner.hess_structure = cb_hess_structure;
    c->inner.hess_values = cb_hess_values;
    c->nlp.self = c;
    c->nlp.bounds = outer_bounds;
    c->nlp.eval_f = outer_f;
    c->nlp.eval_grad_f = outer_grad_f;
    c->nlp.eval_g = outer_g;
    c->nlp.jac_structure = outer_jac_structure;
    c->nlp.jac_values = outer_jac_values;
    c->nlp.hess_structure = outer_hess_structure;
    c->nlp.hess_values = outer_hess_values;
    if (reparametrize(c) != 0) {
        myo_colloc_free(c);
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for a %d-interval transcription", N);
    }
    *out = c;
    return MYO_OK;
}

enum myo_status myo_colloc_new(const struct myo_problem *problem, const struct myo_traj *grid,
                               double shortfall_discount_s, bool midpoint_band,
                               struct myo_colloc **out, struct myo_error *err)
{
    return colloc_new(problem, grid, shortfall_discount_s, midpoint_band, 0.0, -1.0, out, err);
}

enum myo_status myo_colloc_new_free_time(const struct myo_problem *problem,
                                         const struct myo_traj *grid, double t_max,
                                         struct myo_colloc **out, struct myo_error *err)
{
    return colloc_new(problem, grid, 0.0, true, t_max, -1.0, out, err);
}

enum myo_status myo_colloc_new_free_tail(const struct myo_problem *problem,
                                         const struct myo_traj *grid, double t_fixed, double t_max,
                                         struct myo_colloc **out, struct myo_error *err)
{
    return colloc_new(problem, grid, 0.0, true, t_max, t_fixed, out, err);
}

void myo_colloc_free(struct myo_colloc *c)
{
    if (c == NULL)
        return;
    free(c->hd);
    free(c->full_d1);
    free(c->full_d2);
    free(c->half_d1);
    free(c->half_d2);
    free(c->h);
    free(c->full);
    free(c->half);
    free(c->demand_node);
    free(c->demand_mid);
    free(c->mid_lo);
    free(c->mid_hi);
    free(c->node_free);
    free(c->tmap);
    free(c->x_off);
    free(c->keep);
    free(c->jac_pull);
    free(c->hess_pull);
    free(c->jac_row);
    free(c->jac_col);
    free(c->hess_row);
    free(c->hess_col);
    free(c->xb);
    free(c->gb);
    free(c->vb);
    free(c->lb);
    free(c);
}

const struct myo_nlp *myo_colloc_nlp(const struct myo_colloc *c)
{
    return &c->nlp;
}

void myo_colloc_pack(const struct myo_colloc *c, const struct myo_traj *traj, double *y)
{
    int n = c->n, N = c->intervals;
    if (c->shortfall)
        myo_colloc_fill_shortfall(c, y, traj);
    if (c->free_time)
        y[itime(c)] = traj->t[N];
    for (int k = 0; k <= N; k++) {
        for (int i = 0; i < n; i++) {
            double ma = traj->ma[k * n + i], mf = traj->mf[k * n + i];
            y[ima(c, k, i)] = ma;
            /* sigma1 = Mr - s at node k (the room left under eq. 7's recruit-all branch) */
            y[imf(c, k, i)] = k == 0 ? mf : 1.0 - ma - mf - traj->drive[(k - 1) * n + i] / c->ld[i];
            /* sigma2 = s + rho Ma at the end of interval k (the room above the relax branch) */
            if (k < N)
                y[is(c, k, i)] =
                    traj->drive[k * n + i] / c->ld[i] + c->rho[i] * traj->ma[(k + 1) * n + i];
        }
    }
}

void myo_colloc_unpack(const struct myo_colloc *c, const double *y, struct myo_traj *traj)
{
    int n = c->n;
    double *x = c->xb;
    to_x(c, y, x);
    if (c->free_time)
        for (int k = 0; k < c->intervals; k++)
            traj->t[k + 1] = k + 1 == c->intervals ? x[itime(c)]
                             : c->hd[k] > 0.0 ? traj->t[k] + c->hd[k] * (x[itime(c)] - c->t_fixed)
                                              : traj->t[k + 1];
    for (int k = 0; k <= c->intervals; k++) {
        for (int i = 0; i < n; i++) {
            traj->ma[k * n + i] = x[ima(c, k, i)];
            traj->mf[k * n + i] = x[imf(c, k, i)];
            if (k < c->intervals)
                traj->drive[k * n + i] = x[is(c, k, i)] * c->ld[i];
        }
    }
}

void myo_colloc_fill_shortfall(const struct myo_colloc *c, double *x, const struct myo_traj *traj)
{
    int n = c->n;
    double d[2], dd[3];
    for (int k = 0; k <= c->intervals; k++) {
        double sum = 0.0;
        for (int i = 0; i < n; i++)
            sum += moment(c, i, traj->ma[k * n + i], traj->mf[k * n + i], d, dd);
        double gap = c->node_free[k] ? 0.0 : c->demand_node[k] - sum;
        x[isig(c, k)] = gap > 0.0 ? gap : 0.0;
    }
}

double myo_colloc_midpoint_excess(const struct myo_colloc *c, const double *y)
{
    if (!c->has_band)
        return -c->mid_band;
    double *x = c->xb, d[2], dd[3], worst = -c->mid_band; /* -band: no midpoint in a band */
    to_x(c, y, x);
    for (int k = 0; k < c->intervals; k++) {
        double sum = 0.0;
        for (int i = 0; i < c->n; i++) {
            double ma, mf;
            mid_state(c, x, k, i, &ma, &mf);
            sum += moment(c, i, ma, mf, d, dd);
        }
        worst = fmax(worst, fmax(c->mid_lo[k] - sum, sum - c->mid_hi[k]));
    }
    return worst;
}

double myo_colloc_shortfall(const struct myo_colloc *c, const double *x, int k)
{
    return c->shortfall ? x[isig(c, k)] : 0.0;
}
