/* src/verify/schedule.c — the stimulation schedules as a stimulator delivers them, re-simulated
 * with the exact model (see verify.h, myo_verify_schedule).
 *
 * DESIGN: what a stimulator applies is not the plan's u(t) but its samples at the update rate,
 * each held until the next update (and nothing at all where the schedule is off). The same
 * integrator as the verification (simulate.c) runs the model under that held excitation, from
 * the result's initial state, on segments that break at every update (where the held value
 * jumps) and at every break of the plan (where a muscle without a channel, which keeps the
 * plan's u, may jump). The moment it produces is compared with the demand at the start, the
 * middle and the end of every segment. No I/O.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"
#include "simulate.h"
#include "verify.h"

#define SCHEDULE_THRESHOLD 0.01 /* as the collocation's verification (verify.c) */

struct held_ctx {
    const struct myo_problem *problem;
    const struct myo_stimulation_set *set;
    const double *breaks;
    const int *update;               /* per segment: the update in force */
    int channel_of[MYO_MUSCLES_MAX]; /* per muscle: its channel, or -1 */
    myo_plan_fn plan;
    void *plan_ctx;
};

static int held_excitation(int segment, double t, double *u, void *user)
{
    const struct held_ctx *c = user;
    double t_ref = 0.5 * (c->breaks[segment] + c->breaks[segment + 1]);
    c->plan(c->plan_ctx, t, t_ref, u);
    int j = c->update[segment];
    for (int i = 0; i < c->problem->n_muscles; i++) {
        int ch = c->channel_of[i];
        if (ch >= 0) {
            const struct myo_channel_schedule *s = &c->set->channels[ch];
            u[i] = s->value[j] > 0.0 ? s->excitation[j] : 0.0; /* off: no pulse */
        }
    }
    return 0;
}

/* Merges two increasing sequences into out, dropping a time within tol of the previous one. */
static int merge(const double *a, int na, const double *b, int nb, double tol, double *out)
{
    int i = 0, j = 0, n = 0;
    while (i < na || j < nb) {
        double t = (j >= nb || (i < na && a[i] <= b[j])) ? a[i++] : b[j++];
        if (n == 0 || t > out[n - 1] + tol)
            out[n++] = t;
    }
    return n;
}

enum myo_status myo_verify_schedule(const struct myo_problem *problem, const double *plan_breaks,
                                    int n_plan_intervals, myo_plan_fn plan, void *ctx,
                                    struct myo_result *result, struct myo_error *err)
{
    struct myo_stimulation_set *set = &result->stimulation;
    struct myo_schedule_check *out = &set->delivered;
    memset(out, 0, sizeof *out);
    if (set->n_channels <= 0 || set->n_samples <= 0 || result->n_samples <= 0)
        return MYO_OK;
    int n = problem->n_muscles, nu = set->n_samples, np = n_plan_intervals + 1;
    double end = plan_breaks[n_plan_intervals], tol = 1e-12 * fmax(1.0, end);
    enum myo_status rc = MYO_OK;
    double *breaks = malloc(sizeof(double) * (size_t)(nu + np + 1));
    int *update = malloc(sizeof(int) * (size_t)(nu + np + 1));
    double *out_t = malloc(sizeof(double) * (size_t)(2 * (nu + np) + 1));
    double *out_x = malloc(sizeof(double) * (size_t)(2 * (nu + np) + 1) * 3 * (size_t)n);
    if (breaks == NULL || update == NULL || out_t == NULL || out_x == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for the schedule's re-simulation");
        goto done;
    }
    int nb = merge(set->time_s, nu, plan_breaks, np, tol, breaks);
    while (nb > 1 && breaks[nb - 1] > end + tol)
        nb--; /* (updates never pass the end: myo_stimulation_times) */
    if (nb < 2) {
        rc = myo_error_set(err, MYO_E_INTERNAL, "", "a schedule over no time");
        goto done;
    }
    int segments = nb - 1;
    for (int s = 0, j = 0; s < segments; s++) {
        while (j + 1 < nu && set->time_s[j + 1] <= breaks[s] + tol)
            j++;
        update[s] = j;
    }
    int n_out = 0;
    for (int s = 0; s < segments; s++) {
        out_t[n_out++] = breaks[s];
        out_t[n_out++] = 0.5 * (breaks[s] + breaks[s + 1]);
    }
    out_t[n_out++] = breaks[segments];

    struct held_ctx hc = {problem, set, breaks, update, {0}, plan, ctx};
    for (int i = 0; i < n; i++)
        hc.channel_of[i] = -1;
    for (int c = 0; c < set->n_channels; c++)
        if (set->channels[c].muscle >= 0 && set->channels[c].muscle < n)
            hc.channel_of[set->channels[c].muscle] = c;
    double x0[3 * MYO_MUSCLES_MAX];
    for (int i = 0; i < n; i++) {
        double ma = result->muscles[i].active[0], mf = result->muscles[i].fatigued[0];
        x0[3 * i] = ma;
        x0[3 * i + 1] = 1.0 - ma - mf;
        x0[3 * i + 2] = mf;
    }
    rc = myo_simulate(problem->muscles, n, breaks, segments, held_excitation, &hc, x0, out_t, n_out,
                      out_x, NULL, NULL, err);
    if (rc != MYO_OK)
        goto done;
    out->settle_s = myo_verify_settle_s(problem);
    double dfull = myo_model_demand_nm(&problem->load), worst = 0.0;
    for (int k = 0; k < n_out; k++) {
        double moment = 0.0;
        for (int i = 0; i < n; i++) {
            const double *xs = out_x + (size_t)k * 3 * n + 3 * i;
            moment += myo_model_force(&problem->muscles[i], xs[0], xs[2]) *
                      problem->muscles[i].moment_arm_m;
        }
        double res = fabs(moment - myo_demand_at(problem, out_t[k]));
        if (out_t[k] >= out->settle_s && res > worst)
            worst = res;
    }
    out->max_relative_moment_error = worst / dfull;
    out->moment_error_threshold = SCHEDULE_THRESHOLD;
    out->passed = out->max_relative_moment_error <= SCHEDULE_THRESHOLD;
    if (snprintf(out->message, sizeof out->message,
                 "%s: the schedules as delivered (each update held until the next, at %g Hz) "
                 "miss the demand by at most %.3g%% after %g s, %s the %.3g%% threshold",
                 out->passed ? "passed" : "failed", set->rate_hz,
                 100.0 * out->max_relative_moment_error, out->settle_s,
                 out->passed ? "within" : "more than", 100.0 * SCHEDULE_THRESHOLD) < 0)
        out->message[0] = '\0';
done:
    free(breaks);
    free(update);
    free(out_t);
    free(out_x);
    return rc;
}

struct traj_plan_ctx {
    const struct myo_traj *traj;
    const struct myo_muscle *muscles;
};

static void traj_plan(void *ctx, double t, double t_ref, double *u)
{
    const struct traj_plan_ctx *c = ctx;
    int k = myo_traj_segment(c->traj, t_ref);
    for (int i = 0; i < c->traj->n; i++)
        u[i] = myo_traj_excitation(c->traj, c->muscles, k, t, i);
}

enum myo_status myo_verify_schedule_traj(const struct myo_problem *problem,
                                         const struct myo_traj *traj, struct myo_result *result,
                                         struct myo_error *err)
{
    struct traj_plan_ctx c = {traj, problem->muscles};
    return myo_verify_schedule(problem, traj->t, traj->intervals, traj_plan, &c, result, err);
}
