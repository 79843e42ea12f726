/* src/optimize/solve.c — myo_solve(): validate, transcribe, optimize, verify, refine.
 *
 * DESIGN: the orchestration of one solve and the owner of its temporaries (trajectories,
 * transcription, NLP vectors), all freed before returning. The order is always: validate; the
 * static strategy on the grid (the `static_activation` answer, and the initial guess and a
 * feasibility bound for the dynamic objectives); the NLP; sampling into the result; the exact
 * re-simulation; where it finds the moment off by more than the refinement threshold, the
 * offending intervals are split and the NLP solved again from the previous solution.
 */
#include "myoshare/solve.h"

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fourier_run.h"
#include "model/model.h"
#include "model/trajectory.h"
#include "nlp.h"
#include "transcribe/collocation.h"
#include "transcribe/static_opt.h"
#include "verify/verify.h"

#define REFINE_THRESHOLD 0.005 /* relative moment error that makes an interval split */
#define REFINE_PASSES_MAX 3
#define VERIFY_CHECKS 3
#define SHORTFALL_TOL 1e-4 /* relative moment shortfall that counts as not held */

/* Mesh sequencing of the fatigue objective (issue #5), from 1000 intervals on. On a fine grid the
 * optimum is intermittent (the muscles switch on and off in blocks) and Ipopt wanders from the
 * static strategy for hundreds of iterations. Solved first on 30 and then on 300 intervals, each
 * grid starting from the previous one's solution (interpolate(), a primal warm start), the fine
 * grid needs fewer iterations. Measured (elbow-flexors, SCOTCH_PTHREAD_NUMBER=1; iterations cold
 * -> coarse 30 + coarse 300 + fine; objective cold -> sequenced; docs/performance.md):
 *   20 s holding, 1000:   344 -> 64 + 145 + 131   0.078530 -> 0.078390
 *   20 s holding, 2000:   490 -> 64 + 145 + 201   0.078313 -> 0.078291
 *   20 s holding, 3000:   644 -> 64 + 145 + 225   0.078710 -> 0.078268
 *   24 s holding, 1000:   307 -> 40 + 136 + 104   0.174024 -> 0.173890 (+95 feasibility)
 *   24 s holding, 2000:   634 -> 40 + 136 + 363   0.173840 -> 0.173654 (+93 feasibility)
 *   24 s holding, 3000:  1360 -> 40 + 136 + 351   0.173730 -> 0.173651 (+120 feasibility)
 *   20 s from rest, 1000: 285 -> 51 + 191 + 92    0.069664 -> 0.069738 (worse)
 *   20 s from rest, 2000: 415 -> 51 + 191 + 260   0.069545 -> 0.069654 (worse)
 *   20 s from rest, 3000: 690 -> 51 + 191 + 391   0.069605 -> 0.069595
 *   10 s holding, 1000:   300 -> 51 + 182 + 58    0.0043524 -> 0.0043565 (worse)
 *   10 s holding, 2000:   378 -> 51 + 182 + 316   0.0043515 -> 0.0043462
 *   6 s holding, 1000:    300 -> 54 + 134 + 249   0.00054477 -> 0.00054489 (worse)
 *   6 s holding, 2000:    374 -> 54 + 134 + 373   0.00054475 -> 0.00054444
 * The problem has many local optima (cold, 280-320 intervals end anywhere in 0.0789-0.0795, in
 * no order of the grid) and the sequenced solve ends in another one: lower in 9 of 13 cases,
 * up to 0.16 % higher in the others, a spread smaller than the cold solves' own from grid to
 * grid (0.8 %), for 1.03-3.1x less work in fine-grid iterations (4.3x less wall time at
 * 3000 intervals, 24 s: the case that did not finish within 120 s cold). So the default
 * (myo_solver_settings.sequence_min_intervals) is 1000; below it sequencing does not pay (next
 * sentence). Tried and worse: mapping the coarse
 * multipliers onto the fine grid as well (Ipopt's warm_start_init_point): more fine iterations
 * in 4 of 5 cases at 1000-3000 intervals (1000 from 300: 297 against 148; 3000 from 750: 354
 * against 251), the adaptive barrier starting at mu ~ 1e-11 far from the central path; one
 * coarse level only (1000 from 250: 74 fine iterations but 0.4 % worse; from 100: 516); and
 * below 1000 intervals (300 from 30 or 75: 209 and 260 iterations in all against 159 cold, with
 * optima 0.19 % lower; from 30 onto 100-200 intervals: optima 0.01-1.2 % higher). */
#define SEQUENCE_RATIO_MIN 3 /* a level is at least this many times coarser than the next */
/* Only where the coarsest level still resolves the dynamics: its intervals at most 1 s, i.e.
 * horizons up to 30 s (the measurements above are at 6-24 s). Measured beyond: a generated
 * 3-muscle set, 200 s, 2000 intervals (tests/bench/run, growth): 570 iterations in all
 * sequenced (30 intervals of 6.7 s first) against 251 cold, objective 0.03 % higher. */
#define SEQUENCE_COARSE_H_MAX_S 1.0
static const int sequence_levels[] = {30, 300};

static void report_set(struct myo_solver_report *r, enum myo_outcome st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void report_set(struct myo_solver_report *r, enum myo_outcome st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    r->status = st;
    vsnprintf(r->message, sizeof r->message, fmt, ap);
    va_end(ap);
}

/* Splits every interval whose error exceeds the threshold into two, carrying the solution:
 * the new node's state is the exact state at the midpoint under the same held drive. */
static enum myo_status refine(const struct myo_problem *problem, const struct myo_traj *old,
                              const double *interval_error, struct myo_traj *out, int *split,
                              struct myo_error *err)
{
    int n = old->n, N = old->intervals, extra = 0;
    for (int k = 0; k < N; k++)
        if (interval_error[k] > REFINE_THRESHOLD)
            extra++;
    *split = extra;
    enum myo_status rc = myo_traj_init(out, n, N + extra, err);
    if (rc != MYO_OK)
        return rc;
    int j = 0;
    for (int k = 0; k <= N; k++) {
        out->t[j] = old->t[k];
        for (int i = 0; i < n; i++) {
            out->ma[j * n + i] = old->ma[k * n + i];
            out->mf[j * n + i] = old->mf[k * n + i];
            if (k < N)
                out->drive[j * n + i] = old->drive[k * n + i];
        }
        j++;
        if (k < N && interval_error[k] > REFINE_THRESHOLD) {
            double tm = 0.5 * (old->t[k] + old->t[k + 1]);
            out->t[j] = tm;
            for (int i = 0; i < n; i++) {
                myo_traj_state(old, problem->muscles, k, tm, i, &out->ma[j * n + i],
                               &out->mf[j * n + i]);
                out->drive[j * n + i] = old->drive[k * n + i];
            }
            j++;
        }
    }
    return MYO_OK;
}

/* The coarse solution as the initial point on fine's grid: every fine node's state is the
 * exact state of the coarse trajectory at its time, every fine interval holds the drive of the
 * coarse interval around its midpoint (so that, where the grids nest, the fine point satisfies
 * the dynamics exactly). */
static void interpolate(const struct myo_problem *problem, const struct myo_traj *coarse,
                        struct myo_traj *fine)
{
    int n = fine->n;
    for (int j = 0; j <= fine->intervals; j++) {
        int k = myo_traj_segment(coarse, fine->t[j]);
        for (int i = 0; i < n; i++)
            myo_traj_state(coarse, problem->muscles, k, fine->t[j], i, &fine->ma[j * n + i],
                           &fine->mf[j * n + i]);
        if (j == fine->intervals)
            break;
        k = myo_traj_segment(coarse, 0.5 * (fine->t[j] + fine->t[j + 1]));
        for (int i = 0; i < n; i++)
            fine->drive[j * n + i] = coarse->drive[k * n + i];
    }
}

/* Does any muscle have a stimulation limit (max_excitation < 1)? */
static bool limited(const struct myo_problem *problem)
{
    for (int i = 0; i < problem->n_muscles; i++)
        if (problem->muscles[i].max_excitation < 1.0)
            return true;
    return false;
}

static int demand_unreachable(const struct myo_problem *problem, double *capacity)
{
    double cap = 0.0;
    for (int i = 0; i < problem->n_muscles; i++) {
        const struct myo_muscle *m = &problem->muscles[i];
        /* fresh, at its stimulation limit (Ma cannot exceed u) */
        cap += myo_model_moment_gain(m) *
               myo_model_activation(&m->recruitment, fmin(1.0, m->max_excitation), NULL, NULL);
    }
    *capacity = cap;
    return cap < myo_demand_max_nm(problem); /* a profile: its heaviest phase */
}

/* One NLP solve of the collocation transcription on traj's grid, from traj, into traj, with
 * what is left of the request's iteration budget; its iterations and callback time are added to
 * sr, and its progress reports continue sr's iteration count. In shortfall mode, *endurance
 * receives the first time at which the optimal shortfall exceeds SHORTFALL_TOL of the demand
 * (negative when it never does). With mid_excess non-NULL the midpoint band rows are left out and
 * *mid_excess receives how far the solution's midpoints are outside the band
 * (myo_colloc_midpoint_excess(); <= 0: it solves the full problem). */
static enum myo_status solve_colloc(const struct myo_problem *problem, struct myo_traj *traj,
                                    double shortfall_discount_s, struct myo_nlp_settings *settings,
                                    struct myo_nlp_report *report, struct myo_solver_report *sr,
                                    double *endurance, double *mid_excess, struct myo_error *err)
{
    struct myo_colloc *colloc = NULL;
    double *x = NULL;
    bool shortfall = shortfall_discount_s > 0.0;
    enum myo_status rc =
        myo_colloc_new(problem, traj, shortfall_discount_s, mid_excess == NULL, &colloc, err);
    if (rc != MYO_OK)
        return rc;
    const struct myo_nlp *nlp = myo_colloc_nlp(colloc);
    x = malloc(sizeof(double) * (size_t)nlp->n);
    if (x == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d variables", nlp->n);
        goto done;
    }
    myo_colloc_pack(colloc, traj, x);
    double f0 = 0.0;
    nlp->eval_f(nlp->self, x, &f0);
    /* the objective's natural size differs by orders of magnitude between objectives and
     * horizons (int Mf^3 is ~1e-1 and its gradients ~1e-4): scale it to about one */
    settings->obj_scaling = f0 > 1e-12 ? 1.0 / f0 : 1.0;
    /* the shortfall objective is a weighted mean over the nodes: a shortfall of SHORTFALL_TOL
     * at one node of N moves it by about 1e-4 / N, below Ipopt's tolerance on fine grids
     * (measured: 3000 intervals, 24 s, it stopped with 4e-8 left at the last node and the
     * load declared dropped at 23.99 s); scaled by N, one node's shortfall counts */
    if (shortfall)
        settings->obj_scaling = (double)traj->intervals;
    settings->iteration_offset = sr->iterations;
    settings->max_iterations = problem->solver.max_iterations - sr->iterations;
    rc = myo_nlp_solve(nlp, settings, x, report, err);
    if (rc != MYO_OK)
        goto done;
    sr->iterations += report->iterations;
    sr->eval_time_s += report->eval_time_s;
    sr->linear_solver = settings->frontal ? "frontal" : "mumps";
    myo_colloc_unpack(colloc, x, traj);
    if (mid_excess != NULL)
        *mid_excess = myo_colloc_midpoint_excess(colloc, x);
    sr->variables = nlp->n;
    sr->constraints = nlp->m;
    if (endurance != NULL) {
        *endurance = -1.0;
        for (int k = 0; k <= traj->intervals; k++) {
            if (myo_colloc_shortfall(colloc, x, k) > SHORTFALL_TOL) {
                *endurance = k > 0 ? traj->t[k - 1] : 0.0;
                break;
            }
        }
    }
done:
    free(x);
    myo_colloc_free(colloc);
    return rc;
}

/* solver.linear_solver "auto": the frontal factorization (frontal.h) where it was measured
 * faster than MUMPS, up to 15 muscles (docs/performance.md, myoshare solve, MUMPS -> frontal:
 * 3 muscles fatigue 20 s / 300 intervals 1.46 -> 0.68 s; with the dense Schur update, 60
 * fatigue iterations at 20 s, 13 / 15 / 17 muscles 1.71 -> 1.21, 1.75 -> 1.59, 2.18 -> 2.06 s,
 * activation 60 s 0.54 -> 0.37, 0.60 -> 0.43, 0.69 -> 0.57 s; but 20 muscles fatigue 2.62 ->
 * 2.90 s: wide nodes make a wide front, where MUMPS's elimination tree keeps the muscles
 * apart). From 16 muscles its hub order keeps them apart too, on grids with enough nodes to
 * cut into windows (issue 22; CPU, fatigue 20 s, 200 intervals, fixed iterations, frontal /
 * MUMPS: 17 muscles 0.62, 20 0.68, 30 0.81, 40 0.87, 64 1.36; activation 30 muscles 20 s and
 * 60 s 0.70 and 0.66); not for endurance, whose free final time was measured slower there
 * (20 muscles, 300 intervals: 8 iterations in 2.24 s against MUMPS's 5 in 0.73 s) */
static bool uses_frontal(const struct myo_problem *problem)
{
    if (problem->solver.linear_solver == MYO_LINEAR_AUTO)
        return problem->n_muscles <= MYO_FRONTAL_MUSCLES_MAX ||
               (problem->n_muscles <= MYO_FRONTAL_HUB_MUSCLES_MAX &&
                problem->discretization.intervals >= MYO_FRONTAL_HUB_INTERVALS_MIN &&
                problem->objective.kind != MYO_OBJECTIVE_ENDURANCE);
    return problem->solver.linear_solver == MYO_LINEAR_FRONTAL;
}

/* Mesh sequencing (see sequence_levels): solves the coarse levels that are at least
 * SEQUENCE_RATIO_MIN times coarser than traj's grid, the first from the static strategy and each
 * next from the previous, and on success overwrites traj with the last level's solution
 * (*sequenced = true). The iterations count in sr. A level that does not converge ends the
 * sequence: traj keeps its initial point, except that a time limit, a cancellation or the
 * iteration cap is the outcome of the whole solve (*stop = true, reported in sr). */
static enum myo_status sequence(const struct myo_problem *problem, struct myo_traj *traj,
                                struct myo_nlp_settings *settings, struct myo_solver_report *sr,
                                bool *sequenced, bool *stop, struct myo_error *err)
{
    struct myo_traj prev, cur;
    memset(&prev, 0, sizeof prev);
    memset(&cur, 0, sizeof cur);
    enum myo_status rc = MYO_OK;
    *sequenced = *stop = false;
    int levels = (int)(sizeof sequence_levels / sizeof sequence_levels[0]);
    for (int l = 0; l < levels; l++) {
        int N = sequence_levels[l];
        if ((long)N * SEQUENCE_RATIO_MIN > traj->intervals)
            break;
        /* a task profile's breaks must all be nodes of the coarse grid too (validation asks
         * two intervals a break of the request's grid) */
        if (2 * myo_profile_breaks(problem, problem->horizon_s, NULL, 0) > N)
            continue;
        rc = myo_traj_init(&cur, problem->n_muscles, N, err);
        if (rc != MYO_OK)
            goto done;
        myo_traj_problem_grid(&cur, problem);
        if (prev.t == NULL) {
            double endurance = -1.0;
            myo_static_strategy(problem, &cur, &endurance);
        } else {
            interpolate(problem, &prev, &cur);
        }
        struct myo_nlp_report nr;
        settings->pass = 0;
        settings->warm_start = prev.t != NULL;
        rc = solve_colloc(problem, &cur, 0.0, settings, &nr, sr, NULL, NULL, err);
        if (rc != MYO_OK)
            goto done;
        if (nr.outcome == MYO_OUTCOME_TIME_LIMIT || nr.outcome == MYO_OUTCOME_CANCELLED ||
            nr.outcome == MYO_OUTCOME_ITERATION_LIMIT) {
            report_set(sr, nr.outcome, "on the %d-interval sequencing grid: %s", N, nr.message);
            *stop = true;
            goto done;
        }
        if (nr.outcome != MYO_OUTCOME_OPTIMAL && nr.outcome != MYO_OUTCOME_ACCEPTABLE)
            goto done; /* the fine grid starts from the static strategy, as without */
        myo_traj_deinit(&prev);
        prev = cur;
        memset(&cur, 0, sizeof cur);
    }
    if (prev.t != NULL) {
        interpolate(problem, &prev, traj);
        *sequenced = true;
    }
done:
    myo_traj_deinit(&prev);
    myo_traj_deinit(&cur);
    return rc;
}

/* Objective endurance (issue 17 item 1): the longest hold, a free final time. The static
 * strategy gives a feasible plan up to its own endurance E_s (or the whole upper bound), on a
 * uniform grid of [0, E_s]: that grid, scaled by the variable T, is the transcription
 * (myo_colloc_new_free_time()), whose optimum maximises T <= horizon_s. Starting from E_s, not
 * from the upper bound, makes the answer independent of horizon_s while it is not reached
 * (measured on the preset, 300 intervals: 24.8327, 24.8322, 24.8331 s with bounds 40, 60 s and
 * MUMPS; static 22.99 s). One solve: no mesh sequencing, no refinement pass. */
static enum myo_status solve_endurance(const struct myo_problem *problem,
                                       const struct myo_solve_hooks *hooks, double start,
                                       struct myo_result *result, struct myo_error *err)
{
    int n = problem->n_muscles, N = problem->discretization.intervals;
    struct myo_solver_report *sr = &result->solver;
    struct myo_traj traj;
    struct myo_colloc *c = NULL;
    double *x = NULL;
    struct myo_problem *held = malloc(sizeof *held); /* the problem on [0, T] */
    if (held == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the problem");
    *held = *problem;
    enum myo_status rc = myo_traj_init(&traj, n, N, err);
    if (rc != MYO_OK) {
        free(held);
        return rc;
    }
    myo_traj_problem_grid(&traj, problem);
    double e_static = -1.0, unused = -1.0, capacity = 0.0;
    bool ramp = problem->initial_state.kind != MYO_INITIAL_HOLDING;
    myo_static_strategy(problem, &traj, &e_static);
    sr->method = "collocation";
    result->static_endurance_reached = e_static >= 0.0;
    result->static_endurance_s = e_static;
    if (demand_unreachable(problem, &capacity)) {
        sr->method = "static";
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the muscles can produce at most %.4g N m when fresh%s; the load needs %.4g N m",
                   capacity, limited(problem) ? " within their stimulation limits" : "",
                   myo_model_demand_nm(&problem->load));
        result->endurance_reached = true;
        result->endurance_s = 0.0;
    } else if (ramp && e_static >= 0.0 && e_static <= problem->initial_state.ramp_s) {
        /* the ramp keeps its length (only the grid after it scales with T) */
        sr->method = "static";
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the static strategy loses the load at %.4g s, along the %.4g s ramp: no longer "
                   "hold is sought",
                   e_static, problem->initial_state.ramp_s);
        result->endurance_reached = true;
        result->endurance_s = e_static;
    } else {
        double t0 = e_static > 0.0 ? e_static : problem->horizon_s;
        held->horizon_s = t0;
        myo_traj_problem_grid(&traj, held);
        myo_static_strategy(held, &traj, &unused);
        rc = myo_colloc_new_free_time(held, &traj, problem->horizon_s, &c, err);
        if (rc != MYO_OK)
            goto fail;
        const struct myo_nlp *nlp = myo_colloc_nlp(c);
        x = malloc(sizeof(double) * (size_t)nlp->n);
        if (x == NULL) {
            rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d variables", nlp->n);
            goto fail;
        }
        myo_colloc_pack(c, &traj, x);
        struct myo_nlp_settings settings = {
            .tolerance = problem->solver.tolerance,
            .max_iterations = problem->solver.max_iterations,
            .deadline_s = start + problem->solver.time_limit_s,
            .obj_scaling = 1.0, /* -T / t0: about -1 already */
            .derivative_check = problem->solver.derivative_check,
            .hooks = hooks,
            .start_s = start,
            .frontal = uses_frontal(problem),
        };
        struct myo_nlp_report nr;
        rc = myo_nlp_solve(nlp, &settings, x, &nr, err);
        if (rc != MYO_OK)
            goto fail;
        myo_colloc_unpack(c, x, &traj);
        double T = traj.t[N];
        held->horizon_s = T;
        sr->iterations = nr.iterations;
        sr->eval_time_s = nr.eval_time_s;
        sr->constraint_violation = nr.constraint_violation;
        sr->linear_solver = settings.frontal ? "frontal" : "mumps";
        sr->variables = nlp->n;
        sr->constraints = nlp->m;
        bool at_bound = T >= problem->horizon_s * (1.0 - 1e-6);
        if (nr.outcome == MYO_OUTCOME_OPTIMAL || nr.outcome == MYO_OUTCOME_ACCEPTABLE)
            report_set(sr, nr.outcome,
                       at_bound
                           ? "the load is held through the upper bound horizon_s, %.4g s (the "
                             "static strategy: %.4g s)"
                           : "the load is held for %.4g s at most (the static strategy: %.4g s)",
                       T, e_static >= 0.0 ? e_static : problem->horizon_s);
        else
            report_set(sr, nr.outcome, "%s", nr.message);
        result->endurance_reached = !at_bound;
        result->endurance_s = T;
    }
    sr->intervals = N;
    rc = myo_traj_fill_result(&traj, held, result, err);
    if (rc != MYO_OK)
        goto fail;
    sr->objective = held->horizon_s;
    rc = myo_verify(held, &traj, VERIFY_CHECKS, &result->verification, NULL, err);
    if (rc != MYO_OK)
        goto fail;
    rc = myo_verify_schedule_traj(held, &traj, result, err); /* the schedules as delivered */
    if (rc != MYO_OK)
        goto fail;
    sr->wall_time_s = myo_nlp_now() - start;
    free(x);
    myo_colloc_free(c);
    myo_traj_deinit(&traj);
    free(held);
    return MYO_OK;
fail:
    free(x);
    myo_colloc_free(c);
    myo_traj_deinit(&traj);
    free(held);
    myo_result_deinit(result);
    return rc;
}

/* The node of traj nearest to t (a profile's breaks are nodes exactly). */
static double nearest_node(const struct myo_traj *traj, double t)
{
    int k = myo_traj_segment(traj, t);
    if (k + 1 <= traj->intervals && fabs(traj->t[k + 1] - t) < fabs(traj->t[k] - t))
        k++;
    return traj->t[k];
}

static double fresh_capacity(const struct myo_problem *problem)
{
    double cap = 0.0;
    demand_unreachable(problem, &cap);
    return cap;
}

/* Objective endurance with a task profile (issue 17 items 1 and 3; docs/model.md §5): how long
 * the profile can be followed. A profile is fixed in absolute time, so the free final time of
 * solve_endurance() cannot scale the whole grid; instead the search goes phase by phase. The
 * static strategy fails in some segment m (or holds throughout: m is the last one); the grid of
 * [0, t_ref] (t_ref in segment m) is fixed up to the segment's start (after its transition, or
 * the ramp) and its tail scales with the free final time T <= the segment's end
 * (myo_colloc_new_free_tail()): the tail's demand is constant. T inside the segment is the
 * answer; T at its end means the whole segment is held, and the search moves to the next
 * loaded segment (a rest between them is free, so it joins the fixed part), from this plan.
 * When a segment cannot be taken up at all, the answer is the end of the last one held. Each
 * round is one solve; the rounds share the iteration budget and the time limit. */
static enum myo_status solve_endurance_profile(const struct myo_problem *problem,
                                               const struct myo_solve_hooks *hooks, double start,
                                               struct myo_result *result, struct myo_error *err)
{
    int n = problem->n_muscles, N = problem->discretization.intervals;
    struct myo_solver_report *sr = &result->solver;
    struct myo_traj traj, prev;
    memset(&traj, 0, sizeof traj);
    memset(&prev, 0, sizeof prev);
    struct myo_colloc *c = NULL;
    double *x = NULL;
    enum myo_status rc = MYO_OK;
    struct myo_problem *held = malloc(sizeof *held); /* the problem on [0, T] */
    if (held == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the problem");
    *held = *problem;
    double H = problem->horizon_s, e_static = -1.0, unused = -1.0;
    rc = myo_traj_init(&traj, n, N, err);
    if (rc != MYO_OK)
        goto fail;
    myo_traj_problem_grid(&traj, problem);
    myo_static_strategy(problem, &traj, &e_static);
    sr->method = "collocation";
    /* (the frontal factorization orders the dense T row last: measured, 5 s on / 5 s off, 300
     * intervals, 66 iterations in 1.9 s frontal, 65 in 2.9 s MUMPS on a busy machine) */
    bool frontal = uses_frontal(problem);
    sr->linear_solver = frontal ? "frontal" : "mumps";
    double capacity = fresh_capacity(problem);

    /* The first segment searched: where the static strategy fails on the grid of [0, the
     * segment's end] (N intervals), found from its failure on the whole bound's grid, so that
     * neither depends on the bound (it is only an upper bound); a rest is skipped (the static
     * strategy fails at the start of the load after it). Then what it holds is known. */
    double seg_start = 0.0, seg_end = H, hold_from = 0.0;
    int j = myo_profile_segment_at(problem, e_static >= 0.0 ? e_static : H, &seg_start, &seg_end,
                                   &hold_from);
    double known = e_static; /* the static plan holds [0, known] */
    for (int it = 0; it < 16 && e_static >= 0.0; it++) {
        if (!(myo_phase_demand_nm(problem, j) > 0.0))
            j = myo_profile_segment_at(problem, seg_end, &seg_start, &seg_end, &hold_from);
        held->horizon_s = fmin(seg_end, H);
        myo_traj_problem_grid(&traj, held);
        double e = -1.0;
        myo_static_strategy(held, &traj, &e);
        if (e < 0.0 && held->horizon_s >= H * (1.0 - 1e-12)) {
            e_static = -1.0; /* it holds through the bound on this grid */
            break;
        }
        double s1, e1, h1;
        int j1 = myo_profile_segment_at(problem, e < 0.0 ? seg_end : e, &s1, &e1, &h1);
        if (e >= 0.0)
            e_static = e;
        if (e >= 0.0 && s1 == seg_start)
            break; /* it fails in this segment on its own grid */
        j = j1, seg_start = s1, seg_end = e1, hold_from = h1;
    }
    if (e_static >= 0.0) {
        j = myo_profile_segment_at(problem, e_static, &seg_start, &seg_end, &hold_from);
        known = e_static;
        if (!(myo_phase_demand_nm(problem, j) > 0.0)) {
            known = seg_start; /* it failed at the start of the load after this rest */
            j = myo_profile_segment_at(problem, seg_end, &seg_start, &seg_end, &hold_from);
        }
    } else {
        j = myo_profile_segment_at(problem, H, &seg_start, &seg_end, &hold_from);
    }
    result->static_endurance_reached = e_static >= 0.0;
    result->static_endurance_s = e_static;
    bool have_prev = false, through = false, dropped = false;
    enum myo_outcome undecided = MYO_OUTCOME_OPTIMAL; /* else a round's outcome, see below */
    double endurance = H, infeasible_from = INFINITY;
    int back = 0;
    for (;;) {
        double h_m = fmin(seg_end, H);
        if (hold_from >= seg_start + 0.5 * (h_m - seg_start))
            hold_from = seg_start; /* a phase cut by the horizon inside its transition */
        /* the reference grid's tail: from the static strategy's failure, at least a quarter
         * of the segment (T may stretch it 4x); after a segment held whole, the whole next one
         * (measured, 5 s on / 5 s off at 1200 intervals: from a quarter of it, with T down to
         * 2 % of that, Ipopt did not finish in 60 s; from the whole one, with T >= 5 % of it,
         * infeasibility was proven in 516 iterations) */
        double t_ref = h_m;
        if (!have_prev && e_static >= 0.0)
            t_ref = fmin(h_m, fmax(e_static, hold_from + 0.25 * (h_m - hold_from)));
        bool infeasible = myo_phase_demand_nm(problem, j) > capacity; /* even fresh */
        double T = t_ref;
        struct myo_nlp_report nr;
        nr.outcome = MYO_OUTCOME_INFEASIBLE;
        if (!infeasible) {
            held->horizon_s = t_ref;
            myo_traj_deinit(&traj);
            rc = myo_traj_init(&traj, n, N, err);
            if (rc != MYO_OK)
                goto fail;
            myo_traj_problem_grid(&traj, held);
            if (have_prev)
                interpolate(problem, &prev, &traj);
            else
                myo_static_strategy(held, &traj, &unused);
            double t_fix = nearest_node(&traj, hold_from);
            rc = myo_colloc_new_free_tail(held, &traj, t_fix, h_m, &c, err);
            if (rc != MYO_OK)
                goto fail;
            const struct myo_nlp *nlp = myo_colloc_nlp(c);
            x = malloc(sizeof(double) * (size_t)nlp->n);
            if (x == NULL) {
                rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d variables", nlp->n);
                goto fail;
            }
            myo_colloc_pack(c, &traj, x);
            struct myo_nlp_settings settings = {
                .tolerance = problem->solver.tolerance,
                .max_iterations = problem->solver.max_iterations - sr->iterations,
                .iteration_offset = sr->iterations,
                .deadline_s = start + problem->solver.time_limit_s,
                .obj_scaling = 1.0, /* -T / t_ref: about -1 already */
                .derivative_check = problem->solver.derivative_check,
                .hooks = hooks,
                .start_s = start,
                .frontal = frontal,
                .warm_start = have_prev,
            };
            rc = myo_nlp_solve(nlp, &settings, x, &nr, err);
            if (rc != MYO_OK)
                goto fail;
            myo_colloc_unpack(c, x, &traj);
            sr->iterations += nr.iterations;
            sr->eval_time_s += nr.eval_time_s;
            sr->constraint_violation = nr.constraint_violation;
            sr->variables = nlp->n;
            sr->constraints = nlp->m;
            free(x);
            x = NULL;
            myo_colloc_free(c);
            c = NULL;
            T = traj.t[N];
            infeasible = nr.outcome == MYO_OUTCOME_INFEASIBLE;
            if (!infeasible && nr.outcome != MYO_OUTCOME_OPTIMAL &&
                nr.outcome != MYO_OUTCOME_ACCEPTABLE) {
                if (have_prev) {
                    /* undecided (the budget, a cancellation): the plan held so far is the
                     * answer, a lower bound, with the outcome (measured, 5 s on / 5 s off at
                     * 1200 intervals: T at its lower bound in the phase from 50 s, neither
                     * converging nor proven infeasible in 649 iterations) */
                    undecided = nr.outcome;
                    break;
                }
                report_set(sr, nr.outcome, "in the phase from %.4g s: %s", seg_start, nr.message);
                endurance = T;
                break;
            }
        }
        if (infeasible) {
            /* The segment cannot be taken up. The static strategy holds the load at the nodes
             * only, so it may reach further than any plan that keeps the band between them
             * (measured: 170 N, 0.5 s on / 0.5 s off, static 16.45 s, fixed-horizon fatigue
             * infeasible at 16.1 s): without a held plan yet, the search steps back to the
             * load before; with one, it ends there. */
            double ps = seg_start, pe = seg_end, ph = hold_from;
            int pj = j;
            bool stepped = false;
            if (!have_prev && seg_start > 0.0 && back < 8) {
                pj = myo_profile_segment_at(problem, seg_start * (1.0 - 1e-12), &ps, &pe, &ph);
                if (!(myo_phase_demand_nm(problem, pj) > 0.0) && ps > 0.0)
                    pj = myo_profile_segment_at(problem, ps * (1.0 - 1e-12), &ps, &pe, &ph);
                stepped = ps < seg_start && myo_phase_demand_nm(problem, pj) > 0.0;
            }
            if (!stepped) {
                dropped = true;
                break;
            }
            infeasible_from = seg_start;
            j = pj, seg_start = ps, seg_end = pe, hold_from = ph;
            known = seg_start; /* at least the loads before this one, if it is held */
            back++;
            continue;
        }
        if (T < h_m * (1.0 - 1e-6)) {
            endurance = T;
            report_set(sr, nr.outcome,
                       "the profile is followed for %.4g s at most, into the phase from %.4g s "
                       "(the static strategy: %.4g s)",
                       T, seg_start, e_static >= 0.0 ? e_static : H);
            break;
        }
        if (h_m >= H * (1.0 - 1e-12)) {
            through = true;
            endurance = H;
            report_set(sr, nr.outcome,
                       "the profile is followed through the upper bound horizon_s, %.4g s (the "
                       "static strategy: %.4g s)",
                       H, e_static >= 0.0 ? e_static : H);
            break;
        }
        /* the whole segment is held: on to the next load (a rest before it is free) */
        myo_traj_deinit(&prev);
        prev = traj;
        memset(&traj, 0, sizeof traj);
        have_prev = true;
        known = h_m;
        j = myo_profile_segment_at(problem, h_m, &seg_start, &seg_end, &hold_from);
        if (!(myo_phase_demand_nm(problem, j) > 0.0) && seg_end < H - MYO_INTERVAL_MIN_S)
            j = myo_profile_segment_at(problem, seg_end, &seg_start, &seg_end, &hold_from);
        if (seg_start >= infeasible_from) {
            dropped = true; /* the next load is the one found infeasible before */
            break;
        }
    }
    if (undecided != MYO_OUTCOME_OPTIMAL) {
        endurance = known;
        report_set(sr, undecided,
                   "the profile is followed for %.4g s at least; the phase from %.4g s was not "
                   "decided (%s)",
                   known, seg_start, myo_outcome_str(undecided));
        myo_traj_deinit(&traj);
        traj = prev;
        memset(&prev, 0, sizeof prev);
    }
    if (dropped) {
        /* the segment cannot be taken up: the plan up to the last one held */
        endurance = known;
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the profile is followed for %.4g s: the load of the phase from %.4g s cannot "
                   "be taken up (the static strategy: %.4g s)",
                   known, seg_start, e_static >= 0.0 ? e_static : H);
        myo_traj_deinit(&traj);
        if (have_prev) {
            traj = prev;
            memset(&prev, 0, sizeof prev);
        } else {
            held->horizon_s = known > MYO_HORIZON_MIN_S ? known : H;
            rc = myo_traj_init(&traj, n, N, err);
            if (rc != MYO_OK)
                goto fail;
            myo_traj_problem_grid(&traj, held);
            myo_static_strategy(held, &traj, &unused);
            sr->method = "static";
        }
    }
    held->horizon_s = traj.t[traj.intervals];
    result->endurance_reached = !through;
    result->endurance_s = endurance;
    sr->intervals = traj.intervals;
    rc = myo_traj_fill_result(&traj, held, result, err);
    if (rc != MYO_OK)
        goto fail;
    sr->objective = endurance;
    rc = myo_verify(held, &traj, VERIFY_CHECKS, &result->verification, NULL, err);
    if (rc != MYO_OK)
        goto fail;
    sr->wall_time_s = myo_nlp_now() - start;
    myo_traj_deinit(&traj);
    myo_traj_deinit(&prev);
    free(held);
    return MYO_OK;
fail:
    free(x);
    myo_colloc_free(c);
    myo_traj_deinit(&traj);
    myo_traj_deinit(&prev);
    free(held);
    myo_result_deinit(result);
    return rc;
}

/* A fixed-horizon request whose load the shortfall test says is not held through the horizon:
 * the longest hold (solve_endurance) answers. When it is shorter than horizon_s, result is the
 * answer (infeasible, endurance_s, the plan up to it, verified over [0, endurance_s]); when it
 * did not converge, too (its message says so). When it reaches horizon_s, result is emptied
 * but for the iterations spent, status optimal: the caller optimizes the request. */
static enum myo_status longest_hold(const struct myo_problem *problem,
                                    const struct myo_solve_hooks *hooks, double start,
                                    double static_endurance, struct myo_result *result,
                                    struct myo_error *err)
{
    struct myo_solver_report *sr = &result->solver;
    int before = sr->iterations;
    double before_eval = sr->eval_time_s;
    struct myo_problem *longest = malloc(sizeof *longest);
    if (longest == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the problem");
    *longest = *problem;
    longest->objective.kind = MYO_OBJECTIVE_ENDURANCE;
    myo_result_deinit(result);
    myo_result_init(result);
    /* a task profile: how long the profile can be followed */
    bool profile = problem->profile.n_phases > 0;
    enum myo_status rc = profile ? solve_endurance_profile(longest, hooks, start, result, err)
                                 : solve_endurance(longest, hooks, start, result, err);
    free(longest);
    if (rc != MYO_OK)
        return rc;
    sr->iterations += before;
    sr->eval_time_s += before_eval;
    bool converged = sr->status == MYO_OUTCOME_OPTIMAL || sr->status == MYO_OUTCOME_ACCEPTABLE;
    /* the profile search's own infeasible answer: a load it cannot take up (its message) */
    bool dropped = profile && sr->status == MYO_OUTCOME_INFEASIBLE && result->endurance_reached;
    if (converged && !result->endurance_reached) {
        int iterations = sr->iterations;
        double eval_s = sr->eval_time_s;
        myo_result_deinit(result);
        myo_result_init(result);
        sr->iterations = iterations;
        sr->eval_time_s = eval_s;
        sr->method = "collocation";
        sr->status = MYO_OUTCOME_OPTIMAL;
        return MYO_OK;
    }
    if (converged && profile) {
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the profile can be followed for %.4g s at most, not %.4g s (the static "
                   "strategy: %.4g s): the plan returned follows it that long",
                   result->endurance_s, problem->horizon_s,
                   result->static_endurance_reached ? result->static_endurance_s
                                                    : static_endurance);
    } else if (converged) {
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the load can be held for %.4g s at most, not %.4g s (the static strategy: "
                   "%.4g s): the plan returned holds it that long",
                   result->endurance_s, problem->horizon_s, static_endurance);
    } else if (!dropped && strcmp(sr->method, "static") != 0) {
        char why[sizeof sr->message];
        snprintf(why, sizeof why, "%s", sr->message);
        report_set(sr, sr->status, "while seeking the longest hold: %s", why);
        result->endurance_reached = false; /* not a proven limit */
    }
    sr->objective = problem->objective.kind == MYO_OBJECTIVE_FATIGUE ? result->indices.fatigue_s
                                                                     : result->indices.activation_s;
    return MYO_OK;
}

static enum myo_status solve_resolved(const struct myo_problem *problem,
                                      const struct myo_solve_hooks *hooks,
                                      const struct myo_result *warm, struct myo_result *result,
                                      struct myo_error *err);

/* Moment arms given as functions of the elbow angle (docs/model.md, "Moment arms and
 * posture"): the angle is fixed for the whole solve, so each arm is evaluated once, here, into
 * a copy of the problem, and every layer below reads the constant moment_arm_m as before. A
 * problem with constant arms is solved as it is (no copy). */
enum myo_status myo_solve(const struct myo_problem *problem, const struct myo_solve_hooks *hooks,
                          struct myo_result *result, struct myo_error *err)
{
    return myo_solve_from(problem, NULL, hooks, result, err);
}

enum myo_status myo_solve_from(const struct myo_problem *problem, const struct myo_result *start,
                               const struct myo_solve_hooks *hooks, struct myo_result *result,
                               struct myo_error *err)
{
    bool any_fn = false;
    for (int i = 0; i < problem->n_muscles && i < MYO_MUSCLES_MAX; i++)
        any_fn |= problem->muscles[i].arm.n_coef > 0;
    if (!any_fn)
        return solve_resolved(problem, hooks, start, result, err);
    struct myo_problem *copy = malloc(sizeof *copy);
    if (copy == NULL) {
        myo_result_init(result);
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the problem");
    }
    *copy = *problem;
    myo_problem_resolve_arms(copy);
    enum myo_status rc = solve_resolved(copy, hooks, start, result, err);
    free(copy);
    return rc;
}

/* Whether a solved neighbour's result can start this problem's optimizer (myo_solve_from):
 * the fatigue objective on the collocation's constant hold from a holding start (rest and
 * given states fix node 0 and move the grid's ramp node), the same muscles, a neighbour that
 * reached an optimum. Not activation: its cold start, the static strategy with a monotone
 * barrier, is next to the optimum already (5-11 iterations), and a neighbour's took 1.10-1.17x
 * as many (docs/performance.md, "Sweeps"). */
static bool warm_applies(const struct myo_problem *problem, const struct myo_result *w)
{
    return w != NULL && problem->objective.kind == MYO_OBJECTIVE_FATIGUE &&
           problem->discretization.method == MYO_METHOD_COLLOCATION &&
           problem->profile.n_phases == 0 && problem->initial_state.kind == MYO_INITIAL_HOLDING &&
           w->n_muscles == problem->n_muscles && w->n_samples >= 2 && w->time_s != NULL &&
           w->time_s[w->n_samples - 1] > 0.0 &&
           (w->solver.status == MYO_OUTCOME_OPTIMAL || w->solver.status == MYO_OUTCOME_ACCEPTABLE);
}

/* The neighbour's plan carried onto traj's grid in normalised time (t / horizon: the same
 * node times when only a load or a muscle parameter changed, a stretched plan for another
 * horizon): Ma and Mf interpolated linearly between its samples, and the drive of each
 * interval the one that takes this muscle's Ma from node to node under the exact held-drive
 * map (so the Ma rows hold exactly; the Mf rows nearly). */
static void warm_fill(struct myo_traj *traj, const struct myo_problem *problem,
                      const struct myo_result *w)
{
    int n = traj->n, N = traj->intervals, ns = w->n_samples;
    double scale = w->time_s[ns - 1] / traj->t[N];
    int j = 0;
    for (int k = 0; k <= N; k++) {
        double tau = traj->t[k] * scale;
        while (j < ns - 2 && w->time_s[j + 1] <= tau)
            j++;
        double t0 = w->time_s[j], t1 = w->time_s[j + 1];
        double a = t1 > t0 ? (tau - t0) / (t1 - t0) : 0.0;
        a = a < 0.0 ? 0.0 : a > 1.0 ? 1.0 : a;
        for (int i = 0; i < n; i++) {
            const struct myo_muscle_series *m = &w->muscles[i];
            traj->ma[k * n + i] = m->active[j] + a * (m->active[j + 1] - m->active[j]);
            traj->mf[k * n + i] = m->fatigued[j] + a * (m->fatigued[j + 1] - m->fatigued[j]);
        }
    }
    for (int k = 0; k < N; k++)
        for (int i = 0; i < n; i++) {
            struct myo_hold_map map;
            myo_hold_map_compute(&problem->muscles[i].fatigue, traj->t[k + 1] - traj->t[k], &map);
            traj->drive[k * n + i] =
                (traj->ma[(k + 1) * n + i] - map.aa * traj->ma[k * n + i]) / map.ac;
        }
}

static enum myo_status solve_resolved(const struct myo_problem *problem,
                                      const struct myo_solve_hooks *hooks,
                                      const struct myo_result *warm, struct myo_result *result,
                                      struct myo_error *err)
{
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    myo_result_init(result);
    /* the caller's limits were the decoder's (myoshare/problem.h): here what the library takes */
    struct myo_limits ceiling;
    myo_limits_ceiling(&ceiling);
    enum myo_status rc = myo_problem_validate(problem, &ceiling, &errors);
    if (rc != MYO_OK) {
        if (err != NULL)
            *err = errors.items[0];
        return rc;
    }
    if (problem->discretization.method == MYO_METHOD_FOURIER)
        return myo_fourier_run(problem, hooks, result, err);
    double start = myo_nlp_now();
    if (problem->objective.kind == MYO_OBJECTIVE_ENDURANCE && problem->profile.n_phases > 0)
        return solve_endurance_profile(problem, hooks, start, result, err);
    if (problem->objective.kind == MYO_OBJECTIVE_ENDURANCE)
        return solve_endurance(problem, hooks, start, result, err);
    struct myo_traj traj, next;
    memset(&next, 0, sizeof next);
    double *interval_error = NULL;
    rc = myo_traj_init(&traj, problem->n_muscles, problem->discretization.intervals, err);
    if (rc != MYO_OK)
        return rc;
    myo_traj_problem_grid(&traj, problem);

    struct myo_solver_report *sr = &result->solver;
    double endurance = -1.0, capacity = 0.0;
    myo_static_strategy(problem, &traj, &endurance);
    /* a warm start only where the static strategy holds the load throughout: elsewhere the
     * feasibility test decides first, from the static strategy, as without one */
    bool warm_started = endurance < 0.0 && warm_applies(problem, warm);
    sr->method = "collocation";
    bool static_answer = true; /* the static strategy is the answer, not an NLP solution */

    if (demand_unreachable(problem, &capacity)) {
        sr->method = "static";
        report_set(sr, MYO_OUTCOME_INFEASIBLE,
                   "the muscles can produce at most %.4g N m when fresh%s; the load needs %.4g N m",
                   capacity, limited(problem) ? " within their stimulation limits" : "",
                   myo_demand_max_nm(problem));
    } else if (problem->objective.kind == MYO_OBJECTIVE_STATIC) {
        sr->method = "static";
        if (endurance >= 0.0)
            report_set(sr, MYO_OUTCOME_INFEASIBLE,
                       "the instant-by-instant strategy cannot produce the moment after %.4g s",
                       endurance);
        else
            report_set(sr, MYO_OUTCOME_OPTIMAL,
                       "the static problem (eq. 9) was solved at every node");
    } else {
        static_answer = false;
        if (warm_started)
            warm_fill(&traj, problem, warm);
        struct myo_nlp_settings settings = {
            .tolerance = problem->solver.tolerance,
            .deadline_s = start + problem->solver.time_limit_s,
            .derivative_check = problem->solver.derivative_check,
            .hooks = hooks,
            .start_s = start,
            .frontal = uses_frontal(problem),
        };
        struct myo_nlp_report nr;
        if (endurance >= 0.0) {
            /* the static strategy fails inside the horizon: before optimizing, find out whether
             * the load can be held at all, with the always-feasible shortfall problem */
            double held = -1.0;
            rc = solve_colloc(problem, &traj, fmax(endurance, 1.0), &settings, &nr, sr, &held, NULL,
                              err);
            if (rc != MYO_OK)
                goto fail;
            if (nr.outcome != MYO_OUTCOME_OPTIMAL && nr.outcome != MYO_OUTCOME_ACCEPTABLE) {
                report_set(sr, nr.outcome, "while testing feasibility: %s", nr.message);
                goto finished;
            }
            if (held >= 0.0) {
                /* the shortfall says it cannot be held through: how long it can, and the plan
                 * that does, is the longest hold (objective endurance, horizon_s its upper
                 * bound). The shortfall problem alone answered a time that moved with the
                 * horizon and a plan that dipped below the demand between nodes (issue 17) */
                rc = longest_hold(problem, hooks, start, endurance, result, err);
                if (rc != MYO_OK) {
                    myo_traj_deinit(&traj);
                    return rc;
                }
                if (result->solver.status != MYO_OUTCOME_OPTIMAL) { /* the answer */
                    myo_traj_deinit(&traj);
                    return MYO_OK;
                }
                /* held through the horizon after all: optimize it (iterations counted) */
            }
        }
        /* activation is sequenced only near the endurance limit, where its optimum turns
         * intermittent too (measured, 24 s holding: 1000 intervals 691 iterations cold, 629 in
         * all sequenced, 1.4-2.3x less wall time; 3000 intervals past the benchmark's 120 s cold,
         * optimal in 103 s sequenced on the loaded machine); far from it, it converges in ~11
         * iterations cold and sequencing costs more (15-26) */
        bool near_limit = endurance >= 0.0;
        endurance = -1.0;
        bool sequenced = false;
        int seq_min = problem->solver.sequence_min_intervals;
        bool sequenced_kind = problem->objective.kind == MYO_OBJECTIVE_FATIGUE ||
                              (problem->objective.kind == MYO_OBJECTIVE_ACTIVATION && near_limit);
        if (sequenced_kind && !warm_started && seq_min > 0 && traj.intervals >= seq_min &&
            problem->horizon_s <= SEQUENCE_COARSE_H_MAX_S * sequence_levels[0]) {
            bool stop = false;
            rc = sequence(problem, &traj, &settings, sr, &sequenced, &stop, err);
            if (rc != MYO_OK)
                goto fail;
            if (stop)
                goto finished;
        }
        for (int pass = 0;; pass++) {
            settings.pass = pass;
            /* a neighbour's plan is a primal start only, with Ipopt's default barrier: with
             * the small one of a refinement pass (mu_init 1e-5, bound_push 1e-8) it took more
             * iterations than cold on a horizon grid (docs/performance.md, "Sweeps") */
            settings.warm_start = pass > 0 || sequenced;
            /* activation, holding, the static strategy holds the whole horizon: it starts next
             * to the optimum (its objective within ~2e-4), so the barrier starts small and
             * decreases monotonically (measured, docs/performance.md: the growth cases 6-11 ->
             * 4-8 iterations; from rest, where the ramp moves the optimum further, 11 -> 12 and
             * 15 -> 18, so not there) */
            settings.near_optimum = pass == 0 && !near_limit && /* then not sequenced either */
                                    problem->objective.kind == MYO_OBJECTIVE_ACTIVATION &&
                                    problem->initial_state.kind == MYO_INITIAL_HOLDING;
            /* there, too, the optimum keeps the moment between nodes within ~1e-8 of the demand
             * on fine grids, far inside the band, yet the midpoint rows double the KKT
             * factorization's flops for many muscles: solved first without them, and again with
             * them, from that solution, only when a midpoint turns out to be outside the band
             * (coarse grids: 20 s on 10 intervals at a band of 1e-4). Measured (same optimum,
             * docs/performance.md): 30 muscles, 600 s, 6000 intervals 22.3 -> 18.1 s, 1.30 ->
             * 1.12 GB; 3 muscles 1.69 -> 1.48 s */
            bool relaxed = settings.near_optimum; /* the last solve left the band rows out */
            double excess = 0.0;
            rc = solve_colloc(problem, &traj, 0.0, &settings, &nr, sr, NULL,
                              relaxed ? &excess : NULL, err);
            if (rc != MYO_OK)
                goto fail;
            if (relaxed && excess > 0.0 &&
                (nr.outcome == MYO_OUTCOME_OPTIMAL || nr.outcome == MYO_OUTCOME_ACCEPTABLE)) {
                relaxed = false;
                settings.warm_start = true;
                settings.near_optimum = false;
                rc = solve_colloc(problem, &traj, 0.0, &settings, &nr, sr, NULL, NULL, err);
                if (rc != MYO_OK)
                    goto fail;
            }
            sr->objective = nr.objective;
            sr->constraint_violation = nr.constraint_violation;
            report_set(sr, nr.outcome, "%s", nr.message);
            if (nr.outcome == MYO_OUTCOME_INFEASIBLE && !near_limit && problem->n_muscles >= 2 &&
                !relaxed)
                /* the static strategy holds the load at every node, so what cannot be met is
                 * the moment between nodes, the midpoint band (10 s from rest on 8 intervals: on
                 * the ramp the moment sags about 0.2 (h / ramp)^2 = 1.3 % below the chord) */
                report_set(
                    sr, nr.outcome,
                    /* at most 154 characters (20000 intervals, 0.01 %): the report holds 159 */
                    "on %d intervals the moment could not be kept within %.2g %% of the demand "
                    "between nodes (held at them): use more intervals%s",
                    traj.intervals, 100.0 * problem->solver.moment_band,
                    problem->solver.moment_band < MYO_MOMENT_BAND_MAX
                        ? " or a wider solver.moment_band"
                        : "");
            if (nr.outcome != MYO_OUTCOME_OPTIMAL && nr.outcome != MYO_OUTCOME_ACCEPTABLE)
                break;
            if (pass >= REFINE_PASSES_MAX || sr->iterations >= problem->solver.max_iterations)
                break;
            free(interval_error);
            interval_error = malloc(sizeof(double) * (size_t)traj.intervals);
            if (interval_error == NULL) {
                rc = myo_error_set(err, MYO_E_NOMEM, "", "no memory for the verification");
                goto fail;
            }
            rc = myo_verify(problem, &traj, VERIFY_CHECKS, &result->verification, interval_error,
                            err);
            if (rc != MYO_OK)
                goto fail;
            int split = 0;
            rc = refine(problem, &traj, interval_error, &next, &split, err);
            if (rc != MYO_OK)
                goto fail;
            if (split == 0) {
                myo_traj_deinit(&next);
                break;
            }
            myo_traj_deinit(&traj);
            traj = next;
            memset(&next, 0, sizeof next);
            sr->refinements++;
        }
    }
finished:
    sr->intervals = traj.intervals;
    rc = myo_traj_fill_result(&traj, problem, result, err);
    if (rc != MYO_OK)
        goto fail;
    /* the request's objective, without the regularization: the matching Table 2 index */
    sr->objective = problem->objective.kind == MYO_OBJECTIVE_FATIGUE ? result->indices.fatigue_s
                                                                     : result->indices.activation_s;
    if (endurance >= 0.0 && static_answer) {
        result->endurance_reached = true;
        result->endurance_s = endurance;
    }
    rc = myo_verify(problem, &traj, VERIFY_CHECKS, &result->verification, NULL, err);
    if (rc != MYO_OK)
        goto fail;
    rc = myo_verify_schedule_traj(problem, &traj, result, err); /* the schedules as delivered */
    if (rc != MYO_OK)
        goto fail;
    sr->wall_time_s = myo_nlp_now() - start;
    free(interval_error);
    myo_traj_deinit(&traj);
    return MYO_OK;
fail:
    free(interval_error);
    myo_traj_deinit(&traj);
    myo_traj_deinit(&next);
    myo_result_deinit(result);
    return rc;
}
