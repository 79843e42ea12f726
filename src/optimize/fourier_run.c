/* src/optimize/fourier_run.c — myo_fourier_run(): the paper's method, solved and re-simulated.
 *
 * DESIGN: called by myo_solve() for a validated problem with discretization.method fourier; it
 * owns the solve's temporaries (static guess, transcription, NLP vector, simulation chunks),
 * all freed before returning. Order: the static strategy on the grid (the initial guess); the
 * NLP (fourier.c) through myo_nlp_solve(); then the result, which is NOT the transcription's
 * node states: the excitations a clinician would apply are the series u_i(t) themselves, so
 * they are clamped to [0, 1] and integrated with the exact piecewise model (simulate.c), and
 * every returned trajectory, force, residual and index comes from that simulation. The
 * transcription's node states are only compared with it (verification.max_state_error).
 * The simulation runs in chunks of CHUNK intervals, each restarted from the state the previous
 * one ended in, so that its sample buffer stays bounded on long grids.
 */
#include "fourier_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"
#include "model/trajectory.h"
#include "nlp.h"
#include "transcribe/fourier.h"
#include "transcribe/static_opt.h"
#include "verify/simulate.h"
#include "verify/verify.h"

#define SUB 8     /* simulated samples per interval for the indices and the moment check */
#define CHUNK 256 /* intervals per simulation call */
#define STATE_TOL 1e-3
#define MOMENT_SLACK 0.005 /* verification passes at band + this relative moment error */

struct sim_ctx {
    const double *coef; /* n q coefficients of eq. (12) */
    int n, order, q;
    double omega0;
    const struct myo_muscle *muscles; /* their stimulation limits */
};

/* the applied excitation: the series clamped to [0, 1] (eq. 13) and to the muscle's
 * stimulation limit (the transcription keeps it at the nodes; between them the stimulator
 * cannot exceed it either) */
static void applied(const struct sim_ctx *ctx, double t, double *u)
{
    double phi[2 * MYO_FOURIER_ORDER_MAX + 1];
    myo_fourier_basis(ctx->order, ctx->omega0, t, phi);
    for (int i = 0; i < ctx->n; i++) {
        const double *c = ctx->coef + (size_t)i * ctx->q;
        double s = 0.0, top = fmin(1.0, ctx->muscles[i].max_excitation);
        for (int j = 0; j < ctx->q; j++)
            s += c[j] * phi[j];
        u[i] = s < 0.0 ? 0.0 : (s > top ? top : s);
    }
}

/* myo_excitation_fn for the stimulation schedules: the series at t, as the result's samples */
static void applied_at(void *user, double t, double *u)
{
    applied(user, t, u);
}

/* myo_plan_fn: the series is smooth, t_ref does not matter */
static void applied_plan(void *user, double t, double t_ref, double *u)
{
    (void)t_ref;
    applied(user, t, u);
}

static int excitation(int segment, double t, double *u, void *user)
{
    applied(user, t, u);
    return 0;
}

/* Residuals before this are not counted: from rest, 1 s as in verify.c, or the end of the
 * ramp if later (the transcription enforces the band only from there, see fourier.h). */
static double settle_time(const struct myo_problem *problem)
{
    if (problem->initial_state.kind != MYO_INITIAL_REST)
        return 0.0;
    return fmax(1.0, problem->initial_state.ramp_s);
}

/* What the pass over the simulation accumulates. */
struct sim_summary {
    double jf[MYO_MUSCLES_MAX], ja[MYO_MUSCLES_MAX]; /* Table 2 integrals per muscle */
    double max_state_error, max_moment_residual_nm;
    double first_shortfall_s; /* first time after settle_s the moment is band below demand */
    double max_partition_error;
    long steps, switches;
};

/* Simulates the series (ctx) from the transcription's initial state and fills the result
 * samples (times already in result->time_s) and summary. grid holds the nodes and ma, mf the
 * transcription's node states (grid node-major). */
static enum myo_status simulate_series(const struct myo_problem *problem, struct sim_ctx *ctx,
                                       const struct myo_traj *grid, const double *node_ma,
                                       const double *node_mf, double band,
                                       struct myo_result *result, struct sim_summary *sum,
                                       struct myo_error *err)
{
    int n = problem->n_muscles, N = grid->intervals, p = problem->objective.exponent;
    int n_out = result->n_samples, chunk = N < CHUNK ? N : CHUNK;
    size_t cap = (size_t)chunk * SUB + 1 + (size_t)n_out, dim = 3 * (size_t)n;
    double *ts = malloc(sizeof(double) * cap), *xs = malloc(sizeof(double) * cap * dim);
    int *tag = malloc(sizeof(int) * cap); /* >= 0: fine sample J; < 0: output -1 - j */
    double x0[3 * MYO_MUSCLES_MAX], u[MYO_MUSCLES_MAX];
    enum myo_status rc = MYO_OK;
    if (ts == NULL || xs == NULL || tag == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for the re-simulation");
        goto done;
    }
    memset(sum, 0, sizeof *sum);
    sum->first_shortfall_s = -1.0;
    double settle = settle_time(problem);
    double dfull = myo_model_demand_nm(&problem->load), t_end = grid->t[N];
    for (int i = 0; i < n; i++) {
        x0[3 * i] = node_ma[i];
        x0[3 * i + 1] = 1.0 - node_ma[i] - node_mf[i];
        x0[3 * i + 2] = node_mf[i];
    }
    int j_out = 0;
    for (int k0 = 0; k0 < N; k0 += chunk) {
        int k1 = k0 + chunk < N ? k0 + chunk : N;
        bool last = k1 == N;
        /* merge the fine samples k0 SUB .. k1 SUB with the outputs inside [t_k0, t_k1) (up to
         * and including the horizon in the last chunk) */
        int cnt = 0, jf = k0 * SUB, jf_end = k1 * SUB;
        while (jf <= jf_end || j_out < n_out) {
            double tf = INFINITY, to = INFINITY;
            if (jf <= jf_end) {
                int k = jf / SUB < N ? jf / SUB : N - 1, q = jf - k * SUB;
                tf = grid->t[k] + (grid->t[k + 1] - grid->t[k]) * q / SUB;
            }
            if (j_out < n_out) {
                to = fmin(result->time_s[j_out], t_end);
                if (!last && to >= grid->t[k1])
                    to = INFINITY;
            }
            if (tf == INFINITY && to == INFINITY)
                break;
            if (to < tf) {
                ts[cnt] = to;
                tag[cnt++] = -1 - j_out++;
            } else {
                ts[cnt] = tf;
                tag[cnt++] = jf++;
            }
        }
        double breaks[2] = {grid->t[k0], grid->t[k1]};
        struct myo_sim_stats st;
        memset(&st, 0, sizeof st);
        rc = myo_simulate(problem->muscles, n, breaks, 1, excitation, ctx, x0, ts, cnt, xs, NULL,
                          &st, err);
        sum->steps += st.steps;
        sum->switches += st.regime_switches;
        sum->max_partition_error = fmax(sum->max_partition_error, st.max_partition_error);
        if (rc != MYO_OK)
            goto done;
        for (int e = 0; e < cnt; e++) {
            const double *xe = xs + (size_t)e * dim;
            double t = ts[e], mom = 0.0;
            for (int i = 0; i < n; i++)
                mom += myo_model_force(&problem->muscles[i], xe[3 * i], xe[3 * i + 2]) *
                       problem->muscles[i].moment_arm_m;
            double res = mom - myo_demand_at(problem, t);
            if (tag[e] < 0) {
                int j = -1 - tag[e];
                applied(ctx, t, u);
                for (int i = 0; i < n; i++) {
                    const struct myo_muscle *m = &problem->muscles[i];
                    struct myo_muscle_series *s = &result->muscles[i];
                    double ma = xe[3 * i], mf = xe[3 * i + 2];
                    s->excitation[j] = u[i];
                    s->active[j] = ma;
                    s->resting[j] = xe[3 * i + 1];
                    s->fatigued[j] = mf;
                    s->activation[j] = myo_model_activation(&m->recruitment, ma, NULL, NULL);
                    s->force_n[j] = myo_model_force(m, ma, mf);
                }
                result->moment_residual_nm[j] = res;
                continue;
            }
            int J = tag[e];
            if (J == jf_end && !last)
                continue; /* the next chunk's first sample */
            /* composite Simpson on the fine grid (step h / SUB, SUB even) */
            double w = (J == 0 || J == N * SUB) ? 1.0 : (J % 2 == 1 ? 4.0 : 2.0);
            w *= (grid->t[1] - grid->t[0]) / SUB / 3.0;
            for (int i = 0; i < n; i++) {
                const struct myo_muscle *m = &problem->muscles[i];
                double ma = xe[3 * i], mf = xe[3 * i + 2];
                sum->jf[i] += w * myo_model_ipow(mf, p);
                sum->ja[i] +=
                    w * myo_model_ipow(myo_model_activation(&m->recruitment, ma, NULL, NULL), p);
            }
            if (J % SUB == 0) {
                int k = J / SUB;
                for (int i = 0; i < n; i++) {
                    double a = node_ma[k * n + i], b = node_mf[k * n + i];
                    double e_a = fabs(xe[3 * i] - a), e_f = fabs(xe[3 * i + 2] - b);
                    double e_r = fabs(xe[3 * i + 1] - (1.0 - a - b));
                    sum->max_state_error = fmax(sum->max_state_error, fmax(e_a, fmax(e_f, e_r)));
                }
            }
            if (t >= settle) {
                sum->max_moment_residual_nm = fmax(sum->max_moment_residual_nm, fabs(res));
                if (res < -band * dfull && sum->first_shortfall_s < 0.0)
                    sum->first_shortfall_s = t;
            }
        }
        /* the next chunk starts from the last sample, t_k1 (outputs there belong to it) */
        memcpy(x0, xs + (size_t)(cnt - 1) * dim, sizeof(double) * dim);
    }
done:
    free(ts);
    free(xs);
    free(tag);
    return rc;
}

enum myo_status myo_fourier_run(const struct myo_problem *problem,
                                const struct myo_solve_hooks *hooks, struct myo_result *result,
                                struct myo_error *err)
{
    double start = myo_nlp_now(), band = problem->solver.moment_band;
    int n = problem->n_muscles, N = problem->discretization.intervals;
    int order = problem->discretization.order, q = 2 * order + 1;
    struct myo_traj grid;
    struct myo_fourier *f = NULL;
    double *x = NULL, *coef = NULL, *ma = NULL, *mf = NULL;
    myo_result_init(result);
    enum myo_status rc = myo_traj_init(&grid, n, N, err);
    if (rc != MYO_OK)
        return rc;
    myo_traj_uniform_grid(&grid, problem->horizon_s);
    double static_endurance = -1.0;
    myo_static_strategy(problem, &grid, &static_endurance);

    rc = myo_fourier_new(problem, band, true, &f, err);
    if (rc != MYO_OK)
        goto fail;
    const struct myo_nlp *nlp = myo_fourier_nlp(f);
    size_t nodes = ((size_t)N + 1) * (size_t)n;
    x = malloc(sizeof(double) * (size_t)nlp->n);
    coef = malloc(sizeof(double) * (size_t)n * (size_t)q);
    ma = malloc(sizeof(double) * nodes);
    mf = malloc(sizeof(double) * nodes);
    if (x == NULL || coef == NULL || ma == NULL || mf == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d variables", nlp->n);
        goto fail;
    }
    myo_fourier_initial_guess(f, &grid, x);
    double f0 = 0.0;
    nlp->eval_f(nlp->self, x, &f0);
    struct myo_nlp_settings settings = {
        .tolerance = problem->solver.tolerance,
        .max_iterations = problem->solver.max_iterations,
        .deadline_s = start + problem->solver.time_limit_s,
        /* as in solve.c: the objective's natural size (int Mf^3 ~ 1e-1, gradients ~ 1e-4)
         * would make tol meaningless; scale it to about one at the initial point */
        .obj_scaling = f0 > 1e-12 ? 1.0 / f0 : 1.0,
        .derivative_check = problem->solver.derivative_check,
        .hooks = hooks,
        .start_s = start,
    };
    struct myo_nlp_report nr;
    rc = myo_nlp_solve(nlp, &settings, x, &nr, err);
    if (rc != MYO_OK)
        goto fail;

    struct myo_solver_report *sr = &result->solver;
    sr->status = nr.outcome;
    snprintf(sr->message, sizeof sr->message, "%s", nr.message);
    sr->iterations = nr.iterations;
    sr->eval_time_s = nr.eval_time_s;
    sr->constraint_violation = nr.constraint_violation;
    sr->method = "fourier";
    sr->linear_solver = "mumps"; /* the series couples every node: not a chain (frontal.h) */
    sr->intervals = N;
    sr->refinements = 0;
    sr->variables = nlp->n;
    sr->constraints = nlp->m;

    rc = myo_result_alloc_samples(problem, myo_output_times(problem, &grid, NULL), result, err);
    if (rc != MYO_OK)
        goto fail;
    myo_output_times(problem, &grid, result->time_s);
    myo_fourier_coefficients(f, x, coef);
    myo_fourier_node_states(f, x, ma, mf);
    struct sim_ctx ctx = {coef, n, order, q, myo_fourier_omega0(problem), problem->muscles};
    struct sim_summary sum;
    rc = simulate_series(problem, &ctx, &grid, ma, mf, band, result, &sum, err);
    if (rc != MYO_OK)
        goto fail;

    rc = myo_result_fill_stimulation(problem, grid.t[N], applied_at, &ctx, result, err);
    if (rc != MYO_OK)
        goto fail;
    rc = myo_verify_schedule(problem, grid.t, N, applied_plan, &ctx, result, err);
    if (rc != MYO_OK)
        goto fail;
    result->demand_nm = myo_model_demand_nm(&problem->load);
    result->exponent = problem->objective.exponent;
    for (int i = 0; i < n; i++) {
        result->muscles[i].indices.fatigue_s = sum.jf[i];
        result->muscles[i].indices.activation_s = sum.ja[i];
        result->indices.fatigue_s += sum.jf[i];
        result->indices.activation_s += sum.ja[i];
    }
    sr->objective = problem->objective.kind == MYO_OBJECTIVE_FATIGUE ? result->indices.fatigue_s
                                                                     : result->indices.activation_s;

    /* An infeasible NLP is an endurance limit only when the muscles themselves run out: the
     * static strategy (a feasible strategy whenever it holds) must fail inside the horizon
     * too; otherwise it is this order of series (or the band) that cannot follow the demand. */
    if (nr.outcome == MYO_OUTCOME_INFEASIBLE && static_endurance >= 0.0) {
        /* The point Ipopt returns minimises the infeasibility and spreads it over the hold, so
         * its first shortfall comes early (0.08 s at 25 s, measured); the static strategy
         * provably holds until static_endurance, so the estimate is the later of the two. */
        result->endurance_reached = true;
        result->endurance_s = fmax(sum.first_shortfall_s, static_endurance);
        snprintf(sr->message, sizeof sr->message,
                 "%.80s; the static strategy holds the load for %.4g s", nr.message,
                 static_endurance);
    } else if (nr.outcome == MYO_OUTCOME_INFEASIBLE) {
        snprintf(sr->message, sizeof sr->message,
                 "order %d cannot hold eq. 14 to %g%% (the static strategy can): %.80s", order,
                 100.0 * band, nr.message);
    }

    struct myo_verification *vf = &result->verification;
    memset(vf, 0, sizeof *vf);
    vf->settle_s = settle_time(problem);
    vf->max_state_error = sum.max_state_error;
    vf->max_moment_residual_nm = sum.max_moment_residual_nm;
    vf->max_relative_moment_error = sum.max_moment_residual_nm / result->demand_nm;
    vf->max_partition_error = sum.max_partition_error;
    vf->steps = (int)sum.steps;
    vf->regime_switches = (int)sum.switches;
    char what[48];
    snprintf(what, sizeof what, "Fourier order %d, continuous time: ", order);
    myo_verification_judge(vf, what, band + MOMENT_SLACK, STATE_TOL, band);
    sr->wall_time_s = myo_nlp_now() - start;
    rc = MYO_OK;
    goto done;
fail:
    myo_result_deinit(result);
done:
    free(x);
    free(coef);
    free(ma);
    free(mf);
    myo_fourier_free(f);
    myo_traj_deinit(&grid);
    return rc;
}
