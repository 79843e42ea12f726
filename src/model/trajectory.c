/* src/model/trajectory.c — exact hold dynamics, sampling and indices (see trajectory.h). */
#include "trajectory.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

/* (1 - exp(-a h)) / a, and its limit h as a -> 0 */
static double phi1(double a, double h)
{
    if (fabs(a * h) < 1e-8)
        return h * (1.0 - 0.5 * a * h);
    return -expm1(-a * h) / a;
}

void myo_hold_map_compute(const struct myo_fatigue_params *p, double h, struct myo_hold_map *map)
{
    /* eqs. (4) and (6) with C constant: Ma' = C - kf Ma, Mf' = kf Ma - kr Mf. Closed form with
     * D = int_0^h exp(-kr (h - s)) exp(-kf s) ds = exp(-kf h) phi1(kr - kf, h). */
    double ekf = exp(-p->kf * h), ekr = exp(-p->kr * h);
    double d = ekf * phi1(p->kr - p->kf, h);
    map->aa = ekf;
    map->ac = phi1(p->kf, h);
    map->fa = p->kf * d;
    map->ff = ekr;
    map->fc = phi1(p->kr, h) - d;
}

void myo_hold_map_dh(const struct myo_fatigue_params *p, double h, struct myo_hold_map *d1,
                     struct myo_hold_map *d2)
{
    /* from the closed form above: aa = exp(-kf h), ac = phi1(kf, h), ff = exp(-kr h),
     * fa = kf D, fc = phi1(kr, h) - D, with D = int_0^h exp(-kr (h - s)) exp(-kf s) ds, whose
     * derivative (Leibniz) is D' = exp(-kf h) - kr D: no division by kr - kf */
    struct myo_hold_map m;
    myo_hold_map_compute(p, h, &m);
    double kf = p->kf, kr = p->kr, d = m.fa / kf;
    double dd1 = m.aa - kr * d, dd2 = -kf * m.aa - kr * dd1;
    d1->aa = -kf * m.aa;
    d1->ac = m.aa;
    d1->ff = -kr * m.ff;
    d1->fa = kf * dd1;
    d1->fc = m.ff - dd1;
    d2->aa = kf * kf * m.aa;
    d2->ac = -kf * m.aa;
    d2->ff = kr * kr * m.ff;
    d2->fa = kf * dd2;
    d2->fc = -kr * m.ff - dd2;
}

enum myo_status myo_traj_init(struct myo_traj *traj, int n, int intervals, struct myo_error *err)
{
    memset(traj, 0, sizeof *traj);
    size_t nodes = (size_t)intervals + 1;
    traj->t = calloc(nodes, sizeof(double));
    traj->ma = calloc(nodes * (size_t)n, sizeof(double));
    traj->mf = calloc(nodes * (size_t)n, sizeof(double));
    traj->drive = calloc((size_t)intervals * (size_t)n, sizeof(double));
    if (traj->t == NULL || traj->ma == NULL || traj->mf == NULL || traj->drive == NULL) {
        myo_traj_deinit(traj);
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for a %d-interval trajectory",
                             intervals);
    }
    traj->n = n;
    traj->intervals = intervals;
    return MYO_OK;
}

void myo_traj_deinit(struct myo_traj *traj)
{
    if (traj == NULL)
        return;
    free(traj->t);
    free(traj->ma);
    free(traj->mf);
    free(traj->drive);
    memset(traj, 0, sizeof *traj);
}

void myo_traj_uniform_grid(struct myo_traj *traj, double horizon_s)
{
    for (int k = 0; k <= traj->intervals; k++)
        traj->t[k] = horizon_s * (double)k / (double)traj->intervals;
    traj->t[traj->intervals] = horizon_s;
}

#define RAMP_INTERVALS_MIN 16

void myo_traj_problem_grid(struct myo_traj *traj, const struct myo_problem *problem)
{
    int N = traj->intervals;
    double T = problem->horizon_s, ramp = problem->initial_state.ramp_s;
    /* a given state ramps from its own moment: the same grid as from rest */
    bool ramps = problem->initial_state.kind == MYO_INITIAL_REST ||
                 problem->initial_state.kind == MYO_INITIAL_GIVEN;
    if (!ramps || N < 2 || !(ramp > 0.0 && ramp < T)) {
        myo_traj_uniform_grid(traj, T);
        return;
    }
    /* as many intervals on the ramp as a uniform grid would put there, and at least enough
     * (up to half the grid) that the ramp sag stays under half the midpoint band: on the ramp
     * every muscle's Ma rises, and with a held drive the moment sags below the chord between
     * nodes by about 0.2 (h / ramp)^2 of the demand for the preset (measured: 0.7 % at
     * h = ramp / 5). With the default band (0.2 %) that is RAMP_INTERVALS_MIN = 16 intervals,
     * a sag of about 0.08 %; a band of 0.02 % needs 45. */
    int need = (int)ceil(sqrt(0.4 / fmax(problem->solver.moment_band, MYO_MOMENT_BAND_MIN)));
    need = need > RAMP_INTERVALS_MIN ? need : RAMP_INTERVALS_MIN;
    int on_ramp = (int)lround((double)N * ramp / T);
    if (on_ramp < need)
        on_ramp = need < N / 2 ? need : N / 2;
    on_ramp = on_ramp < 1 ? 1 : (on_ramp > N - 1 ? N - 1 : on_ramp);
    for (int k = 0; k <= on_ramp; k++)
        traj->t[k] = ramp * (double)k / (double)on_ramp;
    for (int k = on_ramp + 1; k < N; k++)
        traj->t[k] = ramp + (T - ramp) * (double)(k - on_ramp) / (double)(N - on_ramp);
    traj->t[on_ramp] = ramp;
    traj->t[N] = T;
}

int myo_traj_segment(const struct myo_traj *traj, double t)
{
    int lo = 0, hi = traj->intervals - 1;
    if (t >= traj->t[hi])
        return hi;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (traj->t[mid] <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

void myo_traj_state(const struct myo_traj *traj, const struct myo_muscle *muscles, int k, double t,
                    int i, double *ma, double *mf)
{
    int n = traj->n;
    struct myo_hold_map map;
    myo_hold_map_compute(&muscles[i].fatigue, t - traj->t[k], &map);
    double ma0 = traj->ma[k * n + i], mf0 = traj->mf[k * n + i], c = traj->drive[k * n + i];
    *ma = map.aa * ma0 + map.ac * c;
    *mf = map.fa * ma0 + map.ff * mf0 + map.fc * c;
}

double myo_traj_excitation(const struct myo_traj *traj, const struct myo_muscle *muscles, int k,
                           double t, int i)
{
    double ma, mf;
    myo_traj_state(traj, muscles, k, t, i, &ma, &mf);
    double c = traj->drive[k * traj->n + i];
    const struct myo_fatigue_params *p = &muscles[i].fatigue;
    /* eq. (7) solved for the demand: C = L (u - Ma) */
    double u = ma + (c >= 0.0 ? c / p->ld : c / p->lr);
    return u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
}

double myo_initial_moment_nm(const struct myo_problem *problem)
{
    const struct myo_initial_state *s = &problem->initial_state;
    if (s->kind == MYO_INITIAL_REST)
        return 0.0;
    if (s->kind != MYO_INITIAL_GIVEN)
        return myo_model_demand_nm(&problem->load);
    double m = 0.0;
    for (int i = 0; i < problem->n_muscles; i++)
        m += myo_model_force(&problem->muscles[i], s->ma[i], s->mf[i]) *
             problem->muscles[i].moment_arm_m;
    return m;
}

double myo_demand_at(const struct myo_problem *problem, double t)
{
    double d = myo_model_demand_nm(&problem->load);
    const struct myo_initial_state *s = &problem->initial_state;
    if (s->kind == MYO_INITIAL_REST && t < s->ramp_s)
        return d * (t > 0.0 ? t / s->ramp_s : 0.0);
    if (s->kind == MYO_INITIAL_GIVEN && t < s->ramp_s) {
        /* from the moment the given state produces: the state is fixed at t = 0 */
        double m0 = myo_initial_moment_nm(problem);
        return m0 + (d - m0) * (t > 0.0 ? t / s->ramp_s : 0.0);
    }
    return d;
}

int myo_output_times(const struct myo_problem *problem, const struct myo_traj *traj, double *times)
{
    double dt = problem->output.sample_interval_s, horizon = problem->horizon_s;
    if (dt <= 0.0) {
        if (times != NULL)
            memcpy(times, traj->t, sizeof(double) * ((size_t)traj->intervals + 1));
        return traj->intervals + 1;
    }
    int count = (int)floor(horizon / dt * (1.0 + 1e-12)) + 1;
    bool extra = (double)(count - 1) * dt < horizon * (1.0 - 1e-12);
    if (times != NULL) {
        for (int j = 0; j < count; j++)
            times[j] = (double)j * dt;
        if (extra)
            times[count] = horizon;
    }
    return count + (extra ? 1 : 0);
}

/* The excitations of the trajectory at t, as the result's samples have them: at a node, those of
 * the interval that starts there (myo_traj_segment). */
struct traj_excitation_ctx {
    const struct myo_traj *traj;
    const struct myo_muscle *muscles;
};

static void traj_excitation(void *ctx, double t, double *u)
{
    const struct traj_excitation_ctx *c = ctx;
    int k = myo_traj_segment(c->traj, t);
    for (int i = 0; i < c->traj->n; i++)
        u[i] = myo_traj_excitation(c->traj, c->muscles, k, t, i);
}

enum myo_status myo_traj_fill_result(const struct myo_traj *traj, const struct myo_problem *problem,
                                     struct myo_result *result, struct myo_error *err)
{
    int n = traj->n, p = problem->objective.exponent;
    int count = myo_output_times(problem, traj, NULL);
    enum myo_status rc = myo_result_alloc_samples(problem, count, result, err);
    if (rc != MYO_OK)
        return rc;
    myo_output_times(problem, traj, result->time_s);
    for (int j = 0; j < count; j++) {
        double t = result->time_s[j];
        int k = myo_traj_segment(traj, t);
        double moment = 0.0;
        for (int i = 0; i < n; i++) {
            const struct myo_muscle *m = &problem->muscles[i];
            struct myo_muscle_series *s = &result->muscles[i];
            double ma, mf;
            myo_traj_state(traj, problem->muscles, k, t, i, &ma, &mf);
            s->excitation[j] = myo_traj_excitation(traj, problem->muscles, k, t, i);
            s->active[j] = ma;
            s->fatigued[j] = mf;
            s->resting[j] = 1.0 - ma - mf;
            s->activation[j] = myo_model_activation(&m->recruitment, ma, NULL, NULL);
            s->force_n[j] = myo_model_force(m, ma, mf);
            moment += s->force_n[j] * m->moment_arm_m;
        }
        result->moment_residual_nm[j] = moment - myo_demand_at(problem, t);
    }
    /* Table 2 indices: composite Simpson on 8 sub-steps of every interval, on the exact
     * within-interval states (the states are smooth inside an interval). */
    const int sub = 8;
    result->exponent = p;
    result->indices.fatigue_s = 0.0;
    result->indices.activation_s = 0.0;
    for (int i = 0; i < n; i++) {
        const struct myo_muscle *m = &problem->muscles[i];
        double jf = 0.0, ja = 0.0;
        for (int k = 0; k < traj->intervals; k++) {
            double h = (traj->t[k + 1] - traj->t[k]) / sub;
            for (int q = 0; q <= sub; q++) {
                double w = (q == 0 || q == sub) ? 1.0 : (q % 2 == 1 ? 4.0 : 2.0);
                double ma, mf;
                myo_traj_state(traj, problem->muscles, k, traj->t[k] + q * h, i, &ma, &mf);
                double a = myo_model_activation(&m->recruitment, ma, NULL, NULL);
                jf += w * h / 3.0 * myo_model_ipow(mf, p);
                ja += w * h / 3.0 * myo_model_ipow(a, p);
            }
        }
        result->muscles[i].indices.fatigue_s = jf;
        result->muscles[i].indices.activation_s = ja;
        result->indices.fatigue_s += jf;
        result->indices.activation_s += ja;
    }
    result->demand_nm = myo_model_demand_nm(&problem->load);
    struct traj_excitation_ctx ectx = {traj, problem->muscles};
    return myo_result_fill_stimulation(problem, traj->t[traj->intervals], traj_excitation, &ectx,
                                       result, err);
}

enum myo_status myo_result_alloc_samples(const struct myo_problem *problem, int count,
                                         struct myo_result *result, struct myo_error *err)
{
    size_t bytes = sizeof(double) * (size_t)count;
    result->n_samples = count;
    result->n_muscles = problem->n_muscles;
    result->time_s = malloc(bytes);
    result->moment_residual_nm = malloc(bytes);
    if (result->time_s == NULL || result->moment_residual_nm == NULL)
        goto nomem;
    for (int i = 0; i < problem->n_muscles; i++) {
        struct myo_muscle_series *s = &result->muscles[i];
        snprintf(s->name, sizeof s->name, "%s", problem->muscles[i].name);
        s->excitation = malloc(bytes);
        s->active = malloc(bytes);
        s->resting = malloc(bytes);
        s->fatigued = malloc(bytes);
        s->activation = malloc(bytes);
        s->force_n = malloc(bytes);
        if (s->excitation == NULL || s->active == NULL || s->resting == NULL ||
            s->fatigued == NULL || s->activation == NULL || s->force_n == NULL)
            goto nomem;
    }
    return MYO_OK;
nomem:
    return myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d output samples", count);
}
