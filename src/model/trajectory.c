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

/* With a profile: the breaks of myo_profile_breaks() are nodes; piece i (between two breaks)
 * gets its share of the N intervals by cumulative rounding, at least one, and the ramp at
 * least as many as without a profile. The breaks are listed in traj->drive first (validation
 * keeps them fewer than the intervals; drive has N n >= N entries). */
static bool profile_ramp(const struct myo_problem *problem);

static void profile_grid(struct myo_traj *traj, const struct myo_problem *problem, int need)
{
    int N = traj->intervals;
    double T = problem->horizon_s, *b = traj->drive;
    int M = myo_profile_breaks(problem, T, b, N - 1);
    if (M > N - 1)
        M = N - 1;
    bool ramp = profile_ramp(problem);
    int prev = 0;
    double tprev = 0.0;
    traj->t[0] = 0.0;
    for (int i = 0; i <= M; i++) {
        double tb = i < M ? b[i] : T;
        int at = i < M ? (int)lround((double)N * tb / T) : N;
        int lo = prev + 1, hi = N - (M - i);
        if (i == 0 && ramp)
            lo = prev + (need < N / 2 ? need : N / 2);
        at = at < lo ? lo : at;
        at = at > hi ? hi : at;
        if (at < prev + 1)
            at = prev + 1;
        for (int k = prev + 1; k < at; k++)
            traj->t[k] = tprev + (tb - tprev) * (double)(k - prev) / (double)(at - prev);
        traj->t[at] = tb;
        prev = at;
        tprev = tb;
    }
    memset(traj->drive, 0, sizeof(double) * (size_t)N * (size_t)traj->n);
}

void myo_traj_problem_grid(struct myo_traj *traj, const struct myo_problem *problem)
{
    if (problem->profile.n_phases > 0 && traj->intervals >= 2) {
        int need = (int)ceil(sqrt(0.4 / fmax(problem->solver.moment_band, MYO_MOMENT_BAND_MIN)));
        profile_grid(traj, problem, need > RAMP_INTERVALS_MIN ? need : RAMP_INTERVALS_MIN);
        return;
    }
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

/* ---- task profiles ------------------------------------------------------------------------ */

double myo_phase_demand_nm(const struct myo_problem *problem, int j)
{
    struct myo_load l = problem->load;
    l.weight_n = myo_phase_weight_n(problem, j);
    return myo_model_demand_nm(&l); /* paper eq. (14) with the phase's weight */
}

double myo_demand_max_nm(const struct myo_problem *problem)
{
    if (problem->profile.n_phases <= 0)
        return myo_model_demand_nm(&problem->load);
    double d = 0.0;
    for (int j = 0; j < problem->profile.n_phases; j++)
        d = fmax(d, myo_phase_demand_nm(problem, j));
    return d;
}

static double cycle_s(const struct myo_profile *pr)
{
    double c = 0.0;
    for (int j = 0; j < pr->n_phases; j++)
        c += pr->phases[j].duration_s;
    return c;
}

/* Start of phase j of cycle c: the one formula of every step time (trajectory.h). */
static double step_time(const struct myo_profile *pr, double cycle, long c, int j)
{
    double off = 0.0;
    for (int q = 0; q < j; q++)
        off += pr->phases[q].duration_s;
    return (double)c * cycle + off;
}

/* The segment holding t: phase *j of cycle *c, [*start, *end). Without repeat t past the
 * profile stays in the last phase. */
static void locate(const struct myo_profile *pr, double t, long *c_out, int *j_out, double *start,
                   double *end)
{
    int P = pr->n_phases;
    double cycle = cycle_s(pr);
    long c = 0;
    if (pr->repeat && t > 0.0) {
        c = (long)floor(t / cycle);
        /* floor(t / cycle) may be one off the formula's own boundaries */
        while (c > 0 && t < step_time(pr, cycle, c, 0))
            c--;
        while (t >= step_time(pr, cycle, c + 1, 0))
            c++;
    }
    /* the offsets summed as step_time() sums them, so that a step time compares equal */
    int j = 0;
    double off = 0.0;
    for (int q = 1; q < P; q++) {
        off += pr->phases[q - 1].duration_s;
        if (t >= (double)c * cycle + off)
            j = q;
        else
            break;
    }
    *c_out = c;
    *j_out = j;
    *start = step_time(pr, cycle, c, j);
    *end = j + 1 < P ? step_time(pr, cycle, c, j + 1)
                     : (pr->repeat ? step_time(pr, cycle, c + 1, 0) : INFINITY);
}

/* The phase before segment (c, j), or -1 for the first segment. */
static int previous_phase(const struct myo_profile *pr, long c, int j)
{
    if (j > 0)
        return j - 1;
    return c > 0 ? pr->n_phases - 1 : -1;
}

/* locate() within the problem's horizon: a segment that starts closer than
 * MYO_INTERVAL_MIN_S to the horizon is not part of it (myo_profile_segment_count()), so times
 * there belong to the segment before it. */
static void locate_in(const struct myo_problem *problem, double t, long *c, int *j, double *start,
                      double *end)
{
    const struct myo_profile *pr = &problem->profile;
    locate(pr, t, c, j, start, end);
    if (*start > 0.0 && *start >= problem->horizon_s - MYO_INTERVAL_MIN_S) {
        *end = *start;
        if (*j > 0) {
            (*j)--;
        } else {
            (*c)--;
            *j = pr->n_phases - 1;
        }
        *start = step_time(pr, cycle_s(pr), *c, *j);
    }
}

static bool ramps(const struct myo_problem *problem)
{
    const struct myo_initial_state *s = &problem->initial_state;
    return s->kind == MYO_INITIAL_REST || s->kind == MYO_INITIAL_GIVEN;
}

/* The ramp of an initial rest or given state, with a profile: over ramp_s of the first phase,
 * from the moment the state produces to the first phase's demand; none when it is a rest. */
static bool profile_ramp(const struct myo_problem *problem)
{
    return ramps(problem) && myo_phase_demand_nm(problem, 0) > 0.0 &&
           problem->initial_state.ramp_s < problem->horizon_s;
}

double myo_profile_segment_count(const struct myo_problem *problem, double horizon_s)
{
    const struct myo_profile *pr = &problem->profile;
    if (pr->n_phases <= 0)
        return 0.0;
    double cycle = cycle_s(pr);
    double full = pr->repeat ? floor(horizon_s / cycle) : 0.0;
    if (!(full < 1e12))
        return INFINITY;
    double count = full * pr->n_phases;
    for (int j = 0; j < pr->n_phases; j++)
        if (step_time(pr, cycle, (long)full, j) < horizon_s - MYO_INTERVAL_MIN_S)
            count += 1.0;
    return count < 1.0 ? 1.0 : count;
}

/* Length of the transition at the start of segment (c, j), 0 when there is none: after a step
 * between two loads that differ. */
static double transition_s(const struct myo_problem *problem, long c, int j)
{
    int prev = previous_phase(&problem->profile, c, j);
    if (prev < 0)
        return 0.0;
    double d0 = myo_phase_demand_nm(problem, prev), d1 = myo_phase_demand_nm(problem, j);
    if (!(d0 > 0.0 && d1 > 0.0) || d0 == d1)
        return 0.0;
    return fmin(MYO_TRANSITION_S, 0.5 * problem->profile.phases[j].duration_s);
}

int myo_profile_breaks(const struct myo_problem *problem, double horizon_s, double *out, int max)
{
    const struct myo_profile *pr = &problem->profile;
    if (pr->n_phases <= 0)
        return 0;
    double cycle = cycle_s(pr), limit = horizon_s - MYO_INTERVAL_MIN_S;
    int count = 0;
#define PUT(x)                                                                                     \
    do {                                                                                           \
        if (out != NULL && count < max)                                                            \
            out[count] = (x);                                                                      \
        count++;                                                                                   \
    } while (0)
    if (profile_ramp(problem))
        PUT(problem->initial_state.ramp_s);
    for (long c = 0;; c++) {
        for (int j = 0; j < pr->n_phases; j++) {
            double t = step_time(pr, cycle, c, j);
            if (!(t < limit))
                return count;
            if (t > 0.0)
                PUT(t);
            double tr = transition_s(problem, c, j);
            if (tr > 0.0 && t + tr < limit)
                PUT(t + tr);
        }
        if (!pr->repeat)
            return count;
    }
#undef PUT
}

int myo_profile_segment_at(const struct myo_problem *problem, double t, double *start, double *end,
                           double *hold_from)
{
    long c;
    int j;
    locate_in(problem, t, &c, &j, start, end);
    *hold_from = *start + transition_s(problem, c, j);
    if (c == 0 && j == 0 && profile_ramp(problem))
        *hold_from = problem->initial_state.ramp_s;
    return j;
}

bool myo_demand_range(const struct myo_problem *problem, double ta, double tb, double *lo,
                      double *hi, double *ref)
{
    double tm = 0.5 * (ta + tb);
    const struct myo_profile *pr = &problem->profile;
    if (pr->n_phases <= 0 || (profile_ramp(problem) && tm < problem->initial_state.ramp_s)) {
        *lo = *hi = myo_demand_at(problem, tm);
        *ref = pr->n_phases <= 0 ? myo_model_demand_nm(&problem->load)
                                 : myo_phase_demand_nm(problem, 0);
        return true;
    }
    long c;
    int j;
    double start, end;
    locate_in(problem, tm, &c, &j, &start, &end);
    double d = myo_phase_demand_nm(problem, j);
    *lo = *hi = *ref = d;
    if (!(d > 0.0))
        return false; /* a rest: the muscles free */
    double tr = transition_s(problem, c, j);
    if (tr > 0.0 && tm < start + tr) {
        double d0 = myo_phase_demand_nm(problem, previous_phase(pr, c, j));
        *lo = fmin(d0, d);
        *hi = *ref = fmax(d0, d);
    }
    return true;
}

double myo_initial_moment_nm(const struct myo_problem *problem)
{
    const struct myo_initial_state *s = &problem->initial_state;
    if (s->kind == MYO_INITIAL_REST)
        return 0.0;
    if (s->kind != MYO_INITIAL_GIVEN)
        return problem->profile.n_phases > 0 ? myo_phase_demand_nm(problem, 0)
                                             : myo_model_demand_nm(&problem->load);
    double m = 0.0;
    for (int i = 0; i < problem->n_muscles; i++)
        m += myo_model_force(&problem->muscles[i], s->ma[i], s->mf[i]) *
             problem->muscles[i].moment_arm_m;
    return m;
}

static double profile_demand_at(const struct myo_problem *problem, double t)
{
    const struct myo_profile *pr = &problem->profile;
    long c;
    int j;
    double start, end;
    locate_in(problem, t, &c, &j, &start, &end);
    if (t == start) {
        /* at a step the phase that ends holds on its closed interval, unless it is a rest */
        int prev = previous_phase(pr, c, j);
        if (prev >= 0 && myo_phase_demand_nm(problem, prev) > 0.0)
            return myo_phase_demand_nm(problem, prev);
    }
    return myo_phase_demand_nm(problem, j);
}

double myo_demand_at(const struct myo_problem *problem, double t)
{
    if (problem->profile.n_phases > 0) {
        double d = profile_demand_at(problem, t);
        if (profile_ramp(problem) && t < problem->initial_state.ramp_s) {
            double m0 = myo_initial_moment_nm(problem);
            return m0 + (d - m0) * (t > 0.0 ? t / problem->initial_state.ramp_s : 0.0);
        }
        return d;
    }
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
