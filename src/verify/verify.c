/* src/verify/verify.c — the exact re-simulation check (see verify.h).
 *
 * DESIGN: independent of the transcription on purpose. The only things taken from the solution
 * are the excitation signals u_i(t) (as a clinician would apply them) and the initial state;
 * the states are integrated again by simulate.c, with the three branches of eq. (7) and Mr
 * integrated as its own state.
 */
#include "verify.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"
#include "simulate.h"

/* the pass thresholds of a collocation or static answer (docs/model.md, verification) */
#define MOMENT_THRESHOLD 0.01
#define STATE_THRESHOLD 1e-3

void myo_verification_judge(struct myo_verification *v, const char *what, double threshold,
                            double state_threshold, double band)
{
    bool moment_ok = v->max_relative_moment_error <= threshold;
    bool states_ok = v->max_state_error <= state_threshold;
    bool limits_ok = v->max_excitation_excess <= MYO_EXCITATION_EXCESS_MAX;
    v->moment_error_threshold = threshold;
    v->state_error_threshold = state_threshold;
    v->passed = moment_ok && states_ok && limits_ok;
    char states[96];
    if (states_ok)
        snprintf(states, sizeof states, "states agree to %.2g", v->max_state_error);
    else
        snprintf(states, sizeof states, "states differ by %.2g, more than the %.2g allowed",
                 v->max_state_error, state_threshold);
    /* a stimulation limit exceeded comes first, where the message is never cut */
    char limits[96] = "";
    if (!limits_ok)
        snprintf(limits, sizeof limits,
                 "an excitation exceeds its stimulation limit by %.2g (%.2g allowed); ",
                 v->max_excitation_excess, MYO_EXCITATION_EXCESS_MAX);
    /* sized for the longest verdict; a longer `what` is cut, never overrun */
    if (snprintf(v->message, sizeof v->message,
                 "%s: %s%sthe re-simulated moment misses the demand by at most %.3g%% after %g s, "
                 "%s the %.3g%% pass threshold (the solver's band at its grid points: %.3g%%); %s",
                 v->passed ? "passed" : "failed", limits, what,
                 100.0 * v->max_relative_moment_error, v->settle_s,
                 moment_ok ? "within" : "more than", 100.0 * threshold, 100.0 * band, states) < 0)
        v->message[0] = '\0';
}

/* The largest excess of an excitation over its muscle's stimulation limit. Within an interval
 * u(t) = Ma(t) + C / L with C held and Ma(t) monotone (an exponential towards C / kf), so its
 * largest value is at one end: both ends of every interval (the left limit at t_k+1) give
 * the exact maximum over the horizon. */
static double excitation_excess(const struct myo_problem *problem, const struct myo_traj *traj)
{
    double worst = 0.0;
    for (int k = 0; k < traj->intervals; k++) {
        for (int i = 0; i < traj->n; i++) {
            double lim = problem->muscles[i].max_excitation;
            if (lim >= 1.0)
                continue; /* the excitation is clamped to [0, 1] */
            for (int end = 0; end < 2; end++) {
                double u = myo_traj_excitation(traj, problem->muscles, k, traj->t[k + end], i);
                worst = fmax(worst, u - lim);
            }
        }
    }
    return worst;
}

double myo_verify_settle_s(const struct myo_problem *problem)
{
    const struct myo_initial_state *s = &problem->initial_state;
    /* a profile that starts with a rest has no ramp: its first load starts from free muscles */
    bool profile = problem->profile.n_phases > 0;
    if (profile && !(myo_phase_demand_nm(problem, 0) > 0.0))
        return 0.0;
    if (s->kind == MYO_INITIAL_REST)
        return 1.0;
    /* a given state that does not hold the load yet picks it up along a ramp, like one from
     * rest; one that holds it (a continued treatment) is checked from t = 0 */
    double d = profile ? myo_phase_demand_nm(problem, 0) : myo_model_demand_nm(&problem->load);
    if (s->kind == MYO_INITIAL_GIVEN &&
        fabs(myo_initial_moment_nm(problem) - d) > problem->solver.moment_band * d)
        return 1.0;
    return 0.0;
}

struct excitation_ctx {
    const struct myo_traj *traj;
    const struct myo_muscle *muscles;
};

static int excitation(int segment, double t, double *u, void *user)
{
    const struct excitation_ctx *ctx = user;
    for (int i = 0; i < ctx->traj->n; i++)
        u[i] = myo_traj_excitation(ctx->traj, ctx->muscles, segment, t, i);
    return 0;
}

enum myo_status myo_verify(const struct myo_problem *problem, const struct myo_traj *traj,
                           int checks_per_interval, struct myo_verification *out,
                           double *interval_error, struct myo_error *err)
{
    int n = traj->n, N = traj->intervals, per = checks_per_interval + 1;
    int n_out = N * per + 1;
    enum myo_status rc = MYO_OK;
    double *out_t = malloc(sizeof(double) * (size_t)n_out);
    double *out_x = malloc(sizeof(double) * (size_t)n_out * 3 * (size_t)n);
    double *x0 = malloc(sizeof(double) * 3 * (size_t)n);
    if (out_t == NULL || out_x == NULL || x0 == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for the verification");
        goto done;
    }
    for (int k = 0; k < N; k++)
        for (int q = 0; q < per; q++)
            out_t[k * per + q] = traj->t[k] + (traj->t[k + 1] - traj->t[k]) * q / per;
    out_t[n_out - 1] = traj->t[N];
    for (int i = 0; i < n; i++) {
        x0[3 * i] = traj->ma[i];
        x0[3 * i + 1] = 1.0 - traj->ma[i] - traj->mf[i];
        x0[3 * i + 2] = traj->mf[i];
    }
    struct excitation_ctx ctx = {traj, problem->muscles};
    struct myo_sim_stats stats;
    memset(&stats, 0, sizeof stats);
    rc = myo_simulate(problem->muscles, n, traj->t, N, excitation, &ctx, x0, out_t, n_out, out_x,
                      NULL, &stats, err);
    if (rc != MYO_OK)
        goto done;

    memset(out, 0, sizeof *out);
    out->settle_s = myo_verify_settle_s(problem);
    out->steps = (int)stats.steps;
    out->regime_switches = (int)stats.regime_switches;
    out->max_partition_error = stats.max_partition_error;
    double dfull = myo_model_demand_nm(&problem->load);
    bool profile = problem->profile.n_phases > 0;
    double worst_rel = 0.0;
    if (interval_error != NULL)
        memset(interval_error, 0, sizeof(double) * (size_t)N);
    for (int j = 0; j < n_out; j++) {
        double t = out_t[j];
        int k = j == n_out - 1 ? N - 1 : j / per;
        bool node = j == n_out - 1 || j % per == 0;
        double moment = 0.0;
        for (int i = 0; i < n; i++) {
            const double *xs = out_x + (size_t)j * 3 * n + 3 * i;
            double ma, mf;
            myo_traj_state(traj, problem->muscles, k, t, i, &ma, &mf);
            double e = fmax(fabs(xs[0] - ma), fabs(xs[2] - mf));
            e = fmax(e, fabs(xs[1] - (1.0 - ma - mf)));
            if (e > out->max_state_error)
                out->max_state_error = e;
            moment += myo_model_force(&problem->muscles[i], xs[0], xs[2]) *
                      problem->muscles[i].moment_arm_m;
        }
        double res, ref = dfull;
        if (!profile) {
            res = fabs(moment - myo_demand_at(problem, t));
        } else {
            /* a task profile (docs/model.md): no band in a rest, the moment between the two
             * demands during a transition, relative to the phase's demand */
            double lo, hi;
            double d = myo_demand_at(problem, t);
            bool loaded =
                node ? d > 0.0
                     : myo_demand_range(problem, traj->t[k], traj->t[k + 1], &lo, &hi, &ref);
            if (!loaded)
                continue;
            if (node)
                ref = lo = hi = d;
            else if (lo == hi)
                lo = hi = d; /* the demand at t (on a ramp it is not the midpoint's) */
            res = moment < lo ? lo - moment : (moment > hi ? moment - hi : 0.0);
        }
        if (interval_error != NULL && res / ref > interval_error[k])
            interval_error[k] = res / ref;
        if (t >= out->settle_s && res > out->max_moment_residual_nm)
            out->max_moment_residual_nm = res;
        if (t >= out->settle_s && res / ref > worst_rel)
            worst_rel = res / ref;
    }
    out->max_relative_moment_error = profile ? worst_rel : out->max_moment_residual_nm / dfull;
    out->max_excitation_excess = excitation_excess(problem, traj);
    myo_verification_judge(out, "", MOMENT_THRESHOLD, STATE_THRESHOLD, problem->solver.moment_band);
done:
    free(out_t);
    free(out_x);
    free(x0);
    return rc;
}
