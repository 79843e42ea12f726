/* tests/unit/test_solve.c — myo_solve() end to end on the paper's scenario (preset
 * elbow-flexors, Table 1 load, 20 s, 300 intervals): the paper's direction (Table 2 and its
 * Results section), the invariants of every returned trajectory, the exact re-simulation,
 * infeasibility, cancellation, the time limit, Ipopt's own derivative checker and the adapter's
 * replacement of Ipopt's timers. */
#define _GNU_SOURCE /* RTLD_DEFAULT */
#include <dlfcn.h>
#include <fcntl.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "myoshare/solve.h"

static void paper(struct myo_problem *p, enum myo_objective_kind kind, double horizon)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    p->objective.kind = kind;
    p->horizon_s = horizon;
    /* generous: the suite also runs under valgrind, 30-50x slower */
    p->solver.time_limit_s = 600.0;
}

static double mean(const double *v, int n)
{
    double s = 0.0;
    for (int j = 0; j < n; j++)
        s += v[j];
    return s / n;
}

/* Invariants every returned trajectory satisfies (issue: "to round-off"). */
static void check_invariants(const struct myo_result *r, double node_tol_rel)
{
    for (int i = 0; i < r->n_muscles; i++) {
        const struct myo_muscle_series *s = &r->muscles[i];
        for (int j = 0; j < r->n_samples; j++) {
            CHECK_CLOSE(s->active[j] + s->resting[j] + s->fatigued[j], 1.0, 1e-12, 0);
            CHECK(s->excitation[j] >= 0.0 && s->excitation[j] <= 1.0);
            CHECK(s->active[j] >= -1e-9 && s->fatigued[j] >= -1e-9 && s->resting[j] >= -1e-7);
        }
    }
    if (node_tol_rel > 0)
        for (int j = 0; j < r->n_samples; j++)
            CHECK(fabs(r->moment_residual_nm[j]) <= node_tol_rel * r->demand_nm);
}

static void test_paper_direction(void)
{
    struct myo_problem p;
    struct myo_result ra, rf;
    struct myo_error e;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
    CHECK(myo_solve(&p, NULL, &ra, &e) == MYO_OK);
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    CHECK(myo_solve(&p, NULL, &rf, &e) == MYO_OK);
    CHECK(ra.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(rf.solver.status == MYO_OUTCOME_OPTIMAL);
    printf("activation: %d it, %.3f s, int Mf^3 %.4f s, int a^3 %.3f s\n", ra.solver.iterations,
           ra.solver.wall_time_s, ra.indices.fatigue_s, ra.indices.activation_s);
    printf("fatigue:    %d it, %.3f s, int Mf^3 %.4f s, int a^3 %.3f s\n", rf.solver.iterations,
           rf.solver.wall_time_s, rf.indices.fatigue_s, rf.indices.activation_s);
    /* activation held, far from the limit, starts the barrier small (nlp.h near_optimum): it
     * ends where the adaptive barrier did, 8.3908907 (8.3908911 now; 8.3909 on 100 to 3000
     * intervals in the benchmark) */
    CHECK_CLOSE(ra.indices.activation_s, 8.3908907, 0, 1e-6);
    /* Table 2's direction: the fatigue objective has less fatigue and more activation */
    CHECK(rf.indices.fatigue_s < ra.indices.fatigue_s);
    CHECK(rf.indices.activation_s > ra.indices.activation_s);
    /* the activation optimum co-activates all three muscles the whole time */
    for (int i = 0; i < 3; i++) {
        double lo = 1.0;
        for (int j = 0; j < ra.n_samples; j++)
            lo = fmin(lo, ra.muscles[i].activation[j]);
        CHECK(lo > 0.05);
    }
    /* the fatigue optimum loads the strongest muscle (BIC) most */
    double fbic = mean(rf.muscles[0].force_n, rf.n_samples) * 0.0483;
    double fbra = mean(rf.muscles[1].force_n, rf.n_samples) * 0.0303;
    double fbrd = mean(rf.muscles[2].force_n, rf.n_samples) * 0.0687;
    CHECK(strcmp(rf.muscles[0].name, "BIC") == 0);
    CHECK(fbic > fbra && fbic > fbrd);
    /* invariants; collocation holds eq. (14) at the nodes to 1e-6 of the demand */
    check_invariants(&ra, 1e-6);
    check_invariants(&rf, 1e-6);
    /* and in continuous time: the excitations re-simulated with the exact model */
    CHECK(ra.verification.passed && rf.verification.passed);
    CHECK(ra.verification.max_relative_moment_error <= 0.01);
    CHECK(rf.verification.max_relative_moment_error <= 0.01);
    CHECK(ra.verification.max_partition_error < 1e-9);
    /* the reported objective is the matching index */
    CHECK_CLOSE(ra.solver.objective, ra.indices.activation_s, 1e-12, 0);
    CHECK_CLOSE(rf.solver.objective, rf.indices.fatigue_s, 1e-12, 0);
    /* per-muscle indices add up */
    double sf = 0, sa = 0;
    for (int i = 0; i < 3; i++)
        sf += rf.muscles[i].indices.fatigue_s, sa += rf.muscles[i].indices.activation_s;
    CHECK_CLOSE(sf, rf.indices.fatigue_s, 1e-12, 1e-12);
    CHECK_CLOSE(sa, rf.indices.activation_s, 1e-12, 1e-12);
    CHECK(!ra.endurance_reached && !rf.endurance_reached);
    /* activation held far from the limit is solved without the midpoint band rows (one per
     * interval; the fatigue solve keeps them), and its moment between nodes is inside the band
     * anyway (the verification: far inside it) */
    CHECK(ra.solver.constraints == rf.solver.constraints - 300);
    CHECK(ra.verification.max_relative_moment_error < 1e-2 * p.solver.moment_band);

    /* solver.moment_band bounds the continuous-time moment error. The fatigue optimum uses
     * the whole default band between nodes (measured: 2.0e-3); a band of 1e-4 holds it to
     * 1e-4, at a higher optimum (measured: 0.0791 -> 0.0818), as a narrower feasible set must
     * when both solves find the same local optimum. */
    CHECK(rf.verification.max_relative_moment_error > 0.5 * p.solver.moment_band);
    struct myo_result rt;
    p.solver.moment_band = 1e-4;
    CHECK(myo_solve(&p, NULL, &rt, &e) == MYO_OK);
    printf("fatigue, band 1e-4: %d it, %.3f s, int Mf^3 %.4f s, moment error %.2e\n",
           rt.solver.iterations, rt.solver.wall_time_s, rt.indices.fatigue_s,
           rt.verification.max_relative_moment_error);
    CHECK(rt.solver.status == MYO_OUTCOME_OPTIMAL && rt.verification.passed);
    CHECK(rt.verification.max_relative_moment_error <= 1.05e-4);
    CHECK(rt.indices.fatigue_s > rf.indices.fatigue_s);
    check_invariants(&rt, 1e-6);
    myo_result_deinit(&ra);
    myo_result_deinit(&rf);
    myo_result_deinit(&rt);
}

static void test_static_and_endurance(void)
{
    struct myo_problem p;
    struct myo_result r;
    paper(&p, MYO_OBJECTIVE_STATIC, 30.0);
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    /* the instant-by-instant strategy fails at 23.0 s with this preset (issue #2) */
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(r.endurance_reached);
    CHECK_CLOSE(r.endurance_s, 23.0, 0.1, 0);
    CHECK(r.solver.linear_solver == NULL); /* no optimizer ran */
    check_invariants(&r, 0);
    myo_result_deinit(&r);

    /* past the limit the dynamic objective answers infeasible, fast, with the limit */
    paper(&p, MYO_OBJECTIVE_FATIGUE, 40.0);
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(r.endurance_reached && r.endurance_s > 23.0 && r.endurance_s < 26.0);
    CHECK(r.solver.iterations < 300);
    printf("40 s: %s after %d it, %.2f s: %s\n", myo_outcome_str(r.solver.status),
           r.solver.iterations, r.solver.wall_time_s, r.solver.message);
    myo_result_deinit(&r);

    /* a load the muscles cannot lift at all: infeasible at once, no optimizer */
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.load.weight_n = 1000.0;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(r.solver.iterations == 0);
    CHECK(strstr(r.solver.message, "at most") != NULL);
    myo_result_deinit(&r);
}

static int cancel_at(const struct myo_progress *pr, void *user)
{
    int *seen = user;
    (*seen)++;
    return pr->iteration >= 3;
}

static void test_cancel_and_limits(void)
{
    struct myo_problem p;
    struct myo_result r;
    int seen = 0;
    struct myo_solve_hooks hooks = {cancel_at, &seen};
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    CHECK(myo_solve(&p, &hooks, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_CANCELLED);
    CHECK(seen == 4);
    CHECK(r.n_samples == 301); /* the best point so far is still returned */
    myo_result_deinit(&r);

    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    p.solver.time_limit_s = 0.05;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_TIME_LIMIT);
    CHECK(r.solver.iterations < 100);
    myo_result_deinit(&r);

    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    p.solver.max_iterations = 5;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_ITERATION_LIMIT);
    myo_result_deinit(&r);

    /* an invalid problem is an error with a pointer, and the result holds nothing */
    struct myo_error e;
    paper(&p, MYO_OBJECTIVE_FATIGUE, -1.0);
    CHECK(myo_solve(&p, NULL, &r, &e) == MYO_E_INVALID);
    CHECK(strcmp(e.pointer, "/horizon_s") == 0);
    CHECK(r.time_s == NULL && r.n_samples == 0);
    myo_result_deinit(&r);
}

static void test_rest_and_output_grid(void)
{
    struct myo_problem p;
    struct myo_result r;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.initial_state.kind = MYO_INITIAL_REST;
    p.output.sample_interval_s = 0.25;
    p.discretization.intervals = 200;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(r.n_samples == 41);
    CHECK_CLOSE(r.time_s[40], 10.0, 1e-12, 0);
    for (int i = 0; i < 3; i++)
        CHECK(r.muscles[i].active[0] == 0.0 && r.muscles[i].fatigued[0] == 0.0);
    CHECK(r.verification.passed);
    check_invariants(&r, 0);
    myo_result_deinit(&r);

    /* a coarse grid whose uniform nodes miss the ramp's end (h = 0.4 s, ramp 1 s): with a
     * held drive the moment cannot follow the demand's kink inside an interval, nor rise along
     * the ramp within the midpoint band in 0.4 s steps; this answered "infeasible" (locally
     * infeasible in Ipopt) until the ramp got its own nodes (trajectory.c) */
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.initial_state.kind = MYO_INITIAL_REST;
    p.discretization.intervals = 25;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(r.verification.passed && r.verification.max_relative_moment_error < 0.0025);
    check_invariants(&r, 1e-6);
    myo_result_deinit(&r);

    /* with 8 intervals (4 on the ramp) the moment cannot follow the ramp between nodes: still
     * infeasible, but the message says why and what to do */
    p.discretization.intervals = 8;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(strstr(r.solver.message, "on 8 intervals") != NULL &&
          strstr(r.solver.message, "use more intervals") != NULL);
    /* the default band is the widest a request may ask for: no advice to widen it */
    CHECK(strstr(r.solver.message, "wider") == NULL);
    CHECK(!r.endurance_reached);
    printf("8 intervals from rest: %s\n", r.solver.message);
    myo_result_deinit(&r);
    /* a narrower band than the widest: the message offers both ways out */
    p.solver.moment_band = 5e-4;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    printf("8 intervals from rest, band 5e-4: %s\n", r.solver.message);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(strstr(r.solver.message, "within 0.05 %") != NULL &&
          strstr(r.solver.message, "or a wider solver.moment_band") != NULL);
    myo_result_deinit(&r);
}

struct progress_count {
    int calls, last;
};

static int count_progress(const struct myo_progress *pr, void *user)
{
    struct progress_count *c = user;
    c->calls++;
    c->last = pr->iteration;
    return 0;
}

/* Solves p, which must end optimal and verified, and counts its Ipopt solves: Ipopt reports its
 * iteration 0 too, so every solve (and every refinement pass) adds one progress report more
 * than its iterations. */
static int ipopt_solves(const struct myo_problem *p)
{
    struct progress_count cc = {0, 0};
    struct myo_solve_hooks hooks = {count_progress, &cc};
    struct myo_result r;
    CHECK(myo_solve(p, &hooks, &r, NULL) == MYO_OK);
    printf("%s, %g s, %d intervals: %s, %d it, %d progress reports\n",
           myo_objective_kind_str(p->objective.kind), p->horizon_s, p->discretization.intervals,
           myo_outcome_str(r.solver.status), r.solver.iterations, cc.calls);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.verification.passed);
    int solves = cc.calls - r.solver.iterations - r.solver.refinements;
    myo_result_deinit(&r);
    return solves;
}

/* Mesh sequencing (solve.c), here of the paper scenario's 300 intervals from 30 (the levels at
 * least 3x coarser; by default only from 1000 intervals on: at 300 intervals it is not worth
 * its iterations, 209 against 159). The problem has many local optima and the sequenced solve ends
 * in another one; on this case it is lower than the cold one (measured: 0.078956 against 0.079107),
 * as on most measured fine grids (not all: the numbers are in solve.c). Small enough for the
 * sanitizer builds. */
static void test_mesh_sequencing(void)
{
    struct myo_problem p;
    struct myo_result cold, seq, r;
    struct progress_count cc = {0, 0}, cs = {0, 0};
    struct myo_solve_hooks hc = {count_progress, &cc}, hs = {count_progress, &cs};
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    /* under valgrind the cold-against-sequenced comparison is left out: both are full fatigue
     * solves on the paths the cancellation and the counts below run too */
    if (under_valgrind())
        goto cancel;
    p.solver.sequence_min_intervals = 0;
    CHECK(myo_solve(&p, &hc, &cold, NULL) == MYO_OK);
    p.solver.sequence_min_intervals = 300;
    CHECK(myo_solve(&p, &hs, &seq, NULL) == MYO_OK);
    printf("sequencing, 300 intervals: cold %d it, %.3f s, int Mf^3 %.6f s; sequenced %d it, "
           "%.3f s, %.6f s\n",
           cold.solver.iterations, cold.solver.wall_time_s, cold.solver.objective,
           seq.solver.iterations, seq.solver.wall_time_s, seq.solver.objective);
    CHECK(cold.solver.status == MYO_OUTCOME_OPTIMAL && seq.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(cold.verification.passed && seq.verification.passed);
    CHECK(seq.solver.intervals == 300 && seq.n_samples == 301);
    CHECK(cold.solver.refinements == 0 && seq.solver.refinements == 0);
    /* Ipopt reports its iteration 0 too: one solve cold, two sequenced (30 and 300 intervals),
     * and solver.iterations counts the coarse one */
    CHECK(cc.calls == cold.solver.iterations + 1 && cc.last == cold.solver.iterations);
    CHECK(cs.calls == seq.solver.iterations + 2 && cs.last == seq.solver.iterations);
    CHECK(seq.solver.objective <= cold.solver.objective * (1.0 + 1e-6));
    check_invariants(&seq, 1e-6);
    myo_result_deinit(&cold);
    myo_result_deinit(&seq);

cancel:
    /* a cancellation on a coarse grid ends the whole solve, with the fine grid's result */
    p.solver.sequence_min_intervals = 300;
    int seen = 0;
    struct myo_solve_hooks hooks = {cancel_at, &seen};
    CHECK(myo_solve(&p, &hooks, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_CANCELLED);
    CHECK(seen == 4 && r.solver.iterations == 3);
    CHECK(strstr(r.solver.message, "30-interval") != NULL);
    CHECK(r.n_samples == 301);
    myo_result_deinit(&r);

    /* activation near the endurance limit (the static strategy fails at 23 s) is sequenced:
     * the longest-hold test, the 30-interval level and the fine grid are three Ipopt solves */
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 24.0);
    p.discretization.intervals = 100;
    p.solver.sequence_min_intervals = 90;
    CHECK(ipopt_solves(&p) == 3);

    /* horizons beyond 30 s are not sequenced (the 30-interval level would have intervals
     * longer than 1 s): one Ipopt solve */
    paper(&p, MYO_OBJECTIVE_FATIGUE, 40.0);
    p.load.weight_n = 40.0; /* light enough to hold 40 s */
    p.discretization.intervals = 100;
    p.solver.sequence_min_intervals = 90;
    CHECK(ipopt_solves(&p) == 1);

    /* and far from the limit activation is never sequenced (it converges in ~11 iterations) */
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
    p.solver.sequence_min_intervals = 300;
    CHECK(ipopt_solves(&p) == 1);
}

/* Ipopt's second-order derivative checker on a small problem; it reports on stdout */
static void test_ipopt_derivative_checker(void)
{
    struct myo_problem p;
    struct myo_result r;
    char path[] = "/tmp/myoshare-dcheck-XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    fflush(stdout);
    int saved = dup(STDOUT_FILENO);
    dup2(fd, STDOUT_FILENO);
    for (int kind = 0; kind < 2; kind++) {
        paper(&p, kind == 0 ? MYO_OBJECTIVE_ACTIVATION : MYO_OBJECTIVE_FATIGUE, 4.0);
        p.discretization.intervals = 8;
        p.solver.derivative_check = true;
        p.solver.max_iterations = 1;
        p.objective.exponent = kind == 0 ? 3 : 2;
        myo_solve(&p, NULL, &r, NULL);
        myo_result_deinit(&r);
    }
    fflush(stdout);
    dup2(saved, STDOUT_FILENO);
    close(saved);
    FILE *f = fopen(path, "r");
    char line[512];
    int clean = 0, errors = 0;
    while (f != NULL && fgets(line, sizeof line, f) != NULL) {
        if (strstr(line, "No errors detected by derivative checker") != NULL)
            clean++;
        if (strstr(line, "Derivative checker detected") != NULL)
            errors++;
    }
    if (f != NULL)
        fclose(f);
    close(fd);
    unlink(path);
    CHECK(clean == 2 && errors == 0);
}

/* The two factorizations of the KKT systems (solver.linear_solver): the frontal one
 * (src/linalg/frontal.c, tests/unit/test_frontal.c) and MUMPS solve the same problems. activation
 * has one optimum: both reach it to the tolerance; fatigue has several local optima, and the
 * two paths may end in different ones (measured: 0.0791435 and 0.0791070 at 300 intervals).
 * "auto" takes the frontal one for up to MYO_FRONTAL_MUSCLES_MAX (15) muscles. */
static void test_linear_solvers(void)
{
    struct myo_problem p;
    struct myo_result r[2];
    const enum myo_linear_solver which[2] = {MYO_LINEAR_FRONTAL, MYO_LINEAR_MUMPS};
    /* under valgrind only activation: fatigue from rest runs the same code, 20x longer */
    for (int kind = 0; kind < (under_valgrind() ? 1 : 2); kind++) {
        for (int k = 0; k < 2; k++) {
            paper(&p, kind ? MYO_OBJECTIVE_FATIGUE : MYO_OBJECTIVE_ACTIVATION, 20.0);
            p.initial_state.kind = MYO_INITIAL_REST; /* from rest: the adaptive barrier */
            p.solver.linear_solver = which[k];
            CHECK(myo_solve(&p, NULL, &r[k], NULL) == MYO_OK);
            CHECK(r[k].solver.status == MYO_OUTCOME_OPTIMAL && r[k].verification.passed);
            CHECK(strcmp(r[k].solver.linear_solver, myo_linear_solver_str(which[k])) == 0);
            check_invariants(&r[k], 1e-6);
        }
        printf("%s from rest: frontal %d it, %.3f s, %.7f; mumps %d it, %.3f s, %.7f\n",
               kind ? "fatigue" : "activation", r[0].solver.iterations, r[0].solver.wall_time_s,
               r[0].solver.objective, r[1].solver.iterations, r[1].solver.wall_time_s,
               r[1].solver.objective);
        CHECK_CLOSE(r[0].solver.objective, r[1].solver.objective, 0, kind ? 0.02 : 1e-7);
        myo_result_deinit(&r[0]);
        myo_result_deinit(&r[1]);
    }
    /* auto: frontal for up to MYO_FRONTAL_MUSCLES_MAX muscles, MUMPS from one more on (the three
     * flexors, copied: more capacity for the same load) */
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.discretization.intervals = 50;
    for (int i = 3; i <= MYO_FRONTAL_MUSCLES_MAX; i++) {
        p.muscles[i] = p.muscles[i % 3];
        snprintf(p.muscles[i].name, sizeof p.muscles[i].name, "copy%d", i);
    }
    p.n_muscles = MYO_FRONTAL_MUSCLES_MAX;
    CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_OK);
    CHECK(myo_solve(&p, NULL, &r[0], NULL) == MYO_OK);
    CHECK(r[0].solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(strcmp(r[0].solver.linear_solver, "frontal") == 0);
    p.n_muscles = MYO_FRONTAL_MUSCLES_MAX + 1;
    CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_OK);
    CHECK(myo_solve(&p, NULL, &r[1], NULL) == MYO_OK);
    CHECK(r[1].solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(strcmp(r[1].solver.linear_solver, "mumps") == 0);
    myo_result_deinit(&r[0]);
    myo_result_deinit(&r[1]);
}

/* Without the midpoint rows a coarse grid can leave a midpoint outside the band (20 s on 10
 * intervals, band 1e-4: measured 2.96e-4 off the demand): then the full transcription is solved
 * from that solution, and the answer holds the band. */
static void test_midpoint_fallback(void)
{
    struct myo_problem p;
    struct myo_result r;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
    p.discretization.intervals = 10;
    p.solver.moment_band = 1e-4;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    printf("activation, 10 intervals, band 1e-4: %d it, moment error %.2e, %d rows\n",
           r.solver.iterations, r.verification.max_relative_moment_error, r.solver.constraints);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.verification.passed);
    CHECK(r.solver.constraints == 10 * (2 * 3 + 2) + 1); /* with the midpoint rows */
    CHECK(r.verification.max_relative_moment_error <= 1.05e-4);
    check_invariants(&r, 1e-6);
    myo_result_deinit(&r);
}

/* The FES example of api/examples/fes-limits.json: reverse recruitment, 60 N, BRA limited to a
 * fraction of its stimulus and BRD not stimulated. Every method keeps every excitation within its
 * limit, exactly as re-simulated (verification.max_excitation_excess), the limit binds somewhere
 * (else this would test nothing), the muscle at 0 stays at rest, and a smaller feasible set
 * costs activation (one optimum: the limited optimum cannot be lower). */
static void limits(struct myo_problem *p, enum myo_objective_kind kind, double bra)
{
    paper(p, kind, 20.0);
    p->load.weight_n = 60.0;
    p->discretization.intervals = 200;
    for (int i = 0; i < 3; i++)
        p->muscles[i].recruitment.order = MYO_RECRUIT_REVERSE;
    p->muscles[1].max_excitation = bra;
    p->muscles[2].max_excitation = 0.0;
}

static void check_limited(const struct myo_result *r, const struct myo_problem *p, bool binds)
{
    CHECK(r->solver.status == MYO_OUTCOME_OPTIMAL && r->verification.passed);
    CHECK(r->verification.max_excitation_excess <= MYO_EXCITATION_EXCESS_MAX);
    double top[3] = {0, 0, 0};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < r->n_samples; j++)
            top[i] = fmax(top[i], r->muscles[i].excitation[j]);
    printf("  %s, %s: %s, %d it, objective %.6g, largest u %.6f %.6f %.6f, excess %.2g\n",
           myo_objective_kind_str(p->objective.kind), r->solver.method,
           myo_outcome_str(r->solver.status), r->solver.iterations, r->solver.objective, top[0],
           top[1], top[2], r->verification.max_excitation_excess);
    for (int i = 0; i < 3; i++)
        CHECK(top[i] <= p->muscles[i].max_excitation + MYO_EXCITATION_EXCESS_MAX);
    if (binds)
        CHECK(top[1] >= p->muscles[1].max_excitation - 1e-3);
    for (int j = 0; j < r->n_samples; j++)
        CHECK(r->muscles[2].force_n[j] <= 1e-3 && r->muscles[2].active[j] <= 1e-6);
    check_invariants(r, 0);
}

static void test_stimulation_limits(void)
{
    struct myo_problem p;
    struct myo_result r, free_r;
    const enum myo_objective_kind kinds[3] = {MYO_OBJECTIVE_ACTIVATION, MYO_OBJECTIVE_FATIGUE,
                                              MYO_OBJECTIVE_STATIC};
    printf("stimulation limits (BRA <= 0.15, BRD off):\n");
    for (int q = 0; q < 3; q++) {
        limits(&p, kinds[q], 0.15);
        CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
        check_limited(&r, &p, true);
        check_invariants(&r, q == 2 ? 0 : 1e-6);
        if (q == 0) {
            limits(&p, kinds[q], 1.0);
            p.muscles[2].max_excitation = 1.0;
            CHECK(myo_solve(&p, NULL, &free_r, NULL) == MYO_OK);
            CHECK(free_r.solver.status == MYO_OUTCOME_OPTIMAL);
            CHECK(r.solver.objective >= free_r.solver.objective * (1.0 - 1e-7));
            myo_result_deinit(&free_r);
        }
        myo_result_deinit(&r);
    }
    /* the paper's method: u(t_k) <= the limit at the nodes, the series applied clamped to it */
    limits(&p, MYO_OBJECTIVE_ACTIVATION, 0.15);
    p.discretization.method = MYO_METHOD_FOURIER;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    check_limited(&r, &p, true);
    myo_result_deinit(&r);

    /* limits that leave too little even fresh: infeasible at once, and the message says why */
    paper(&p, MYO_OBJECTIVE_FATIGUE, 10.0);
    p.muscles[0].max_excitation = 0.2;
    p.muscles[1].max_excitation = 0.2;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE && r.solver.iterations == 0);
    CHECK(strstr(r.solver.message, "within their stimulation limits") != NULL);
    myo_result_deinit(&r);
}

/* A given initial state (initial_state.kind "given"). Given the state of rest (Ma = Mf = 0,
 * Mr = 1) it is the same problem as kind "rest" and gives the same answer, bit for bit. Two
 * solves chained, the second starting from the first one's final state, start exactly there:
 * that state holds the load, so the ramp is flat and the verification counts from t = 0; and a
 * tired start costs fatigue: the second 10 s accumulate more of it than a fresh 10 s. A tired
 * patient at rest picks the load up along the ramp. */
static void given_from(struct myo_problem *p, const struct myo_result *r, int j)
{
    p->initial_state.kind = MYO_INITIAL_GIVEN;
    p->initial_state.n_given = r->n_muscles;
    for (int i = 0; i < r->n_muscles; i++) {
        p->initial_state.ma[i] = r->muscles[i].active[j];
        p->initial_state.mr[i] = r->muscles[i].resting[j];
        p->initial_state.mf[i] = r->muscles[i].fatigued[j];
    }
}

static void test_given_state(void)
{
    struct myo_problem p;
    struct myo_result rest, given, first, second;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.discretization.intervals = 100;
    p.initial_state.kind = MYO_INITIAL_REST;
    CHECK(myo_solve(&p, NULL, &rest, NULL) == MYO_OK);
    given_from(&p, &rest, 0);
    CHECK(p.initial_state.ma[0] == 0.0 && p.initial_state.mr[0] == 1.0);
    CHECK(myo_solve(&p, NULL, &given, NULL) == MYO_OK);
    CHECK(rest.solver.status == MYO_OUTCOME_OPTIMAL && given.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(given.solver.iterations == rest.solver.iterations);
    CHECK(given.solver.objective == rest.solver.objective && given.n_samples == rest.n_samples);
    for (int j = 0; j < rest.n_samples; j++)
        CHECK(given.muscles[1].excitation[j] == rest.muscles[1].excitation[j]);
    CHECK(given.verification.settle_s == 1.0 && given.verification.passed);
    myo_result_deinit(&rest);
    myo_result_deinit(&given);

    paper(&p, MYO_OBJECTIVE_FATIGUE, 10.0);
    p.discretization.intervals = 150;
    CHECK(myo_solve(&p, NULL, &first, NULL) == MYO_OK);
    given_from(&p, &first, first.n_samples - 1);
    CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_OK);
    CHECK(myo_solve(&p, NULL, &second, NULL) == MYO_OK);
    printf("chained: first (fresh) %s, int Mf^3 %.6f; second %s, %d it, int Mf^3 %.6f; %s\n",
           myo_outcome_str(first.solver.status), first.indices.fatigue_s,
           myo_outcome_str(second.solver.status), second.solver.iterations,
           second.indices.fatigue_s, second.verification.message);
    CHECK(second.solver.status == MYO_OUTCOME_OPTIMAL && second.verification.passed);
    for (int i = 0; i < 3; i++) {
        int last = first.n_samples - 1;
        CHECK(second.muscles[i].active[0] == first.muscles[i].active[last]);
        CHECK(second.muscles[i].fatigued[0] == first.muscles[i].fatigued[last]);
        CHECK(second.muscles[i].resting[0] == first.muscles[i].resting[last]);
    }
    CHECK(second.verification.settle_s == 0.0);
    CHECK(fabs(second.moment_residual_nm[0]) <= 1e-6 * second.demand_nm);
    CHECK(second.indices.fatigue_s > first.indices.fatigue_s);
    check_invariants(&second, 1e-6);
    myo_result_deinit(&first);
    myo_result_deinit(&second);

    /* tired and at rest: the moment starts at 0 and ramps to the load */
    paper(&p, MYO_OBJECTIVE_FATIGUE, 8.0);
    p.discretization.intervals = 150;
    p.initial_state.kind = MYO_INITIAL_GIVEN;
    p.initial_state.n_given = 3;
    for (int i = 0; i < 3; i++) {
        p.initial_state.ma[i] = 0.0;
        p.initial_state.mf[i] = 0.1 + 0.05 * i;
        p.initial_state.mr[i] = 1.0 - p.initial_state.mf[i];
    }
    CHECK(myo_solve(&p, NULL, &given, NULL) == MYO_OK);
    CHECK(given.solver.status == MYO_OUTCOME_OPTIMAL && given.verification.passed);
    CHECK(given.verification.settle_s == 1.0);
    CHECK(fabs(given.moment_residual_nm[0]) <= 1e-9 * given.demand_nm);
    CHECK(given.muscles[0].force_n[0] == 0.0);
    CHECK(given.muscles[2].fatigued[0] == 0.2);
    check_invariants(&given, 1e-6);
    myo_result_deinit(&given);
}

/* Objective endurance (issue 17 item 1): the longest hold, a free final time. On the preset it
 * holds longer than the static strategy (22.99 s) and at least the 24.4 s the issue asks for;
 * the plan, re-simulated with the exact model, holds the load within the 1 % band up to
 * endurance_s (the verification, over [0, endurance_s]), and a fixed-horizon fatigue solve of
 * 1.01 endurance_s is infeasible; the upper bound does not move the answer (0.1 %). With
 * reverse (FES) recruitment and a heavier load (170 N, where it ends) likewise. */
static void test_endurance(void)
{
    struct myo_problem p;
    struct myo_result r, r60, f;
    paper(&p, MYO_OBJECTIVE_ENDURANCE, 40.0);
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    printf("endurance, normal: %s, %d it, %.2f s: %.4f s (static %.4f s); %s\n",
           myo_outcome_str(r.solver.status), r.solver.iterations, r.solver.wall_time_s,
           r.endurance_s, r.static_endurance_s, r.verification.message);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.endurance_reached);
    CHECK(r.static_endurance_reached && fabs(r.static_endurance_s - 23.0) < 0.1);
    CHECK(r.endurance_s >= 24.4 && r.endurance_s < 26.0);
    CHECK(r.verification.passed && r.verification.max_relative_moment_error <= 0.01);
    CHECK(r.time_s[r.n_samples - 1] == r.endurance_s && r.solver.objective == r.endurance_s);
    check_invariants(&r, 1e-6);
    paper(&p, MYO_OBJECTIVE_ENDURANCE, 60.0);
    CHECK(myo_solve(&p, NULL, &r60, NULL) == MYO_OK);
    printf("endurance, upper bound 60 s: %.4f s\n", r60.endurance_s);
    CHECK(r60.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(fabs(r60.endurance_s - r.endurance_s) <= 1e-3 * r.endurance_s);
    paper(&p, MYO_OBJECTIVE_FATIGUE, 1.01 * r.endurance_s);
    CHECK(myo_solve(&p, NULL, &f, NULL) == MYO_OK);
    printf("fatigue at 1.01 x endurance: %s: %s\n", myo_outcome_str(f.solver.status),
           f.solver.message);
    CHECK(f.solver.status == MYO_OUTCOME_INFEASIBLE);
    /* a fixed horizon beyond the limit answers with the longest hold and its plan, whatever
     * the objective and the horizon: the same endurance_s (0.1 %), a plan up to it that the
     * re-simulation holds within the band (the verification over [0, endurance_s]) */
    CHECK(f.endurance_reached && fabs(f.endurance_s - r.endurance_s) <= 1e-3 * r.endurance_s);
    CHECK(f.time_s[f.n_samples - 1] == f.endurance_s);
    CHECK(f.verification.passed && f.verification.max_relative_moment_error <= 0.01);
    check_invariants(&f, 1e-6);
    myo_result_deinit(&f);
    if (!under_valgrind()) { /* two more solves: 30 s under valgrind */
        paper(&p, MYO_OBJECTIVE_ACTIVATION, 35.0);
        CHECK(myo_solve(&p, NULL, &f, NULL) == MYO_OK);
        printf("activation at 35 s: %s: %s\n", myo_outcome_str(f.solver.status), f.solver.message);
        CHECK(f.solver.status == MYO_OUTCOME_INFEASIBLE);
        CHECK(f.endurance_reached && fabs(f.endurance_s - r.endurance_s) <= 1e-3 * r.endurance_s);
        CHECK(f.time_s[f.n_samples - 1] == f.endurance_s && f.verification.passed);
        myo_result_deinit(&f);
    }
    myo_result_deinit(&r);
    myo_result_deinit(&r60);

    paper(&p, MYO_OBJECTIVE_ENDURANCE, 60.0);
    p.load.weight_n = 170.0;
    for (int i = 0; i < 3; i++)
        p.muscles[i].recruitment.order = MYO_RECRUIT_REVERSE;
    CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
    printf("endurance, reverse, 170 N: %s, %d it, %.2f s: %.4f s (static %.4f s)\n",
           myo_outcome_str(r.solver.status), r.solver.iterations, r.solver.wall_time_s,
           r.endurance_s, r.static_endurance_s);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.verification.passed);
    CHECK(r.endurance_s > r.static_endurance_s);
    p.objective.kind = MYO_OBJECTIVE_FATIGUE;
    p.horizon_s = 1.01 * r.endurance_s;
    CHECK(myo_solve(&p, NULL, &f, NULL) == MYO_OK);
    CHECK(f.solver.status == MYO_OUTCOME_INFEASIBLE);
    myo_result_deinit(&r);
    myo_result_deinit(&f);

    /* from rest (the ramp keeps its 1 s, the rest of the grid scales) and from a tired state
     * at rest (Mf = 0.05): measured 25.26 s from rest (the ramp asks half the load on average
     * for its second: longer than the 24.83 s held from t = 0) and 19.55 s tired; both longer
     * than their static strategies, verified, and the 1.01 check infeasible */
    double fresh = 0.0;
    for (int q = 0; q < 2; q++) {
        paper(&p, MYO_OBJECTIVE_ENDURANCE, 40.0);
        p.initial_state.kind = q == 0 ? MYO_INITIAL_REST : MYO_INITIAL_GIVEN;
        /* a channel: its schedule covers the plan, up to endurance_s, not the upper bound */
        p.muscles[1].stimulation =
            (struct myo_stimulation){true, "2", true, 40.0, MYO_STIM_PULSE_WIDTH, 50.0, 250.0};
        p.output.stimulation_rate_hz = 40.0;
        if (q == 1) {
            p.initial_state.n_given = 3;
            for (int i = 0; i < 3; i++) {
                p.initial_state.ma[i] = 0.0;
                p.initial_state.mf[i] = 0.05;
                p.initial_state.mr[i] = 0.95;
            }
        }
        CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
        printf("endurance, %s: %s, %d it, %.2f s: %.4f s (static %.4f s)\n",
               myo_initial_kind_str(p.initial_state.kind), myo_outcome_str(r.solver.status),
               r.solver.iterations, r.solver.wall_time_s, r.endurance_s, r.static_endurance_s);
        CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.verification.passed);
        CHECK(r.endurance_s > r.static_endurance_s);
        if (q == 0)
            fresh = r.endurance_s;
        else
            CHECK(r.endurance_s < fresh);
        check_invariants(&r, 1e-6);
        const struct myo_stimulation_set *set = &r.stimulation;
        CHECK(set->n_channels == 1 && set->channels[0].muscle == 1);
        CHECK(set->n_samples == (int)floor(r.endurance_s * 40.0) + 1);
        CHECK(set->n_samples > 0 && set->time_s[set->n_samples - 1] <= r.endurance_s &&
              set->time_s[set->n_samples - 1] > r.endurance_s - 1.0 / 40.0);
        p.muscles[1].stimulation.enabled = false;
        p.objective.kind = MYO_OBJECTIVE_FATIGUE;
        p.horizon_s = 1.01 * r.endurance_s;
        CHECK(myo_solve(&p, NULL, &f, NULL) == MYO_OK);
        CHECK(f.solver.status == MYO_OUTCOME_INFEASIBLE);
        myo_result_deinit(&r);
        myo_result_deinit(&f);
    }
}

/* The stimulation schedules against their closed form: with the output samples at the update
 * instants (sample_interval_s = 1 / rate), every update's value is the linear map of the
 * result's own excitation there (docs/model.md, stimulation schedules), for the collocation's
 * held drive and the Fourier series alike. */
static void test_stimulation_schedule(void)
{
    for (int method = 0; method < 2; method++) {
        struct myo_problem p;
        struct myo_result r;
        paper(&p, MYO_OBJECTIVE_FATIGUE, 5.0);
        p.discretization.intervals = 50;
        if (method == 1) {
            p.discretization.method = MYO_METHOD_FOURIER;
            p.discretization.order = 3;
        }
        for (int i = 0; i < 3; i++)
            p.muscles[i].recruitment.order = MYO_RECRUIT_REVERSE;
        p.muscles[0].stimulation =
            (struct myo_stimulation){true, "1", true, 30.0, MYO_STIM_PULSE_WIDTH, 80.0, 350.0};
        p.muscles[2].stimulation =
            (struct myo_stimulation){true, "brd", false, 25.0, MYO_STIM_CURRENT, 12.0, 45.0};
        p.output.stimulation_rate_hz = 8.0;
        p.output.sample_interval_s = 0.125;
        CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
        CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL && r.verification.passed);
        const struct myo_stimulation_set *set = &r.stimulation;
        CHECK(r.n_samples == 41 && set->n_samples == 41 && set->n_channels == 2);
        CHECK(set->channels[0].muscle == 0 && set->channels[1].muscle == 2);
        int nonzero = 0;
        for (int c = 0; c < set->n_channels && set->n_samples == r.n_samples; c++) {
            const struct myo_channel_schedule *ch = &set->channels[c];
            const struct myo_stimulation *st = &p.muscles[ch->muscle].stimulation;
            for (int j = 0; j < set->n_samples; j++) {
                double u = r.muscles[ch->muscle].excitation[j];
                double want =
                    u <= 1e-6 ? 0.0 : st->threshold + u * (st->saturation - st->threshold);
                CHECK_CLOSE(set->time_s[j], j / 8.0, 1e-15, 0);
                CHECK_CLOSE(r.time_s[j], set->time_s[j], 1e-12, 0);
                CHECK_CLOSE(ch->excitation[j], u, 1e-12, 0);
                CHECK_CLOSE(ch->value[j], want, 1e-9, 1e-12);
                CHECK(ch->value[j] == 0.0 ||
                      (ch->value[j] >= st->threshold && ch->value[j] <= st->saturation));
                nonzero += ch->value[j] > 0.0;
            }
        }
        CHECK(nonzero > 40); /* the plan stimulates: the check above is not all zeros */
        /* the schedules as delivered (held between updates), re-simulated: passed at 8 Hz; the
         * hold's error is first order in 1 / rate, so it shrinks about 6x from 8 to 50 Hz
         * (collocation: the plan itself is exact), and at 1000 Hz it is the plan's own error
         * (Fourier: its band) */
        const struct myo_schedule_check *d = &set->delivered;
        CHECK(d->passed && d->moment_error_threshold == 0.01 && strstr(d->message, "8 Hz"));
        double e8 = d->max_relative_moment_error, v = r.verification.max_relative_moment_error;
        printf("schedule as delivered, %s: %.3g at 8 Hz (the plan: %.3g)\n",
               method ? "fourier" : "collocation", e8, v);
        myo_result_deinit(&r);
        const double rates[2][2] = {{2.0, 50.0}, {1000.0, 0.0}};
        double e[2] = {0.0, 0.0};
        for (int k = 0; k < 2 && rates[method][k] > 0.0; k++) {
            p.output.stimulation_rate_hz = rates[method][k];
            p.output.sample_interval_s = 0.0;
            CHECK(myo_solve(&p, NULL, &r, NULL) == MYO_OK);
            e[k] = r.stimulation.delivered.max_relative_moment_error;
            printf("  at %g Hz: %.3g\n", rates[method][k], e[k]);
            myo_result_deinit(&r);
        }
        if (method == 0) {
            CHECK(e[0] > e8 && e8 > 3.0 * e[1] && v < 1e-5);
        } else {
            CHECK(fabs(e[0] - v) <= 1e-4 && e8 >= e[0]);
        }
    }
}

/* The Ipopt adapter (src/optimize/nlp.c) defines Ipopt's CpuTime() and SysTime() in the place of
 * Ipopt's own, whose getrusage() calls were a tenth of a 3-muscle solve: the definitions this
 * process's calls bind to are the adapter's (the monotonic clock, and 0), not Ipopt's (the
 * process's own CPU times, which are far below the time since boot). */
static void test_ipopt_timers(void)
{
    double (*cpu)(void) = NULL, (*sys)(void) = NULL;
    *(void **)&cpu = dlsym(RTLD_DEFAULT, "_ZN5Ipopt7CpuTimeEv");
    *(void **)&sys = dlsym(RTLD_DEFAULT, "_ZN5Ipopt7SysTimeEv");
    CHECK(cpu != NULL && sys != NULL);
    if (cpu == NULL || sys == NULL)
        return;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    double now = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
    CHECK(fabs(cpu() - now) < 1.0);
    CHECK(sys() == 0.0);
}

/* Two results are the same to the last bit: iterations, objective, both indices, every
 * sample of every trajectory and the verification. */
static bool same_result(const struct myo_result *a, const struct myo_result *b)
{
    if (a->solver.status != b->solver.status || a->solver.iterations != b->solver.iterations ||
        a->solver.objective != b->solver.objective || a->n_samples != b->n_samples ||
        a->n_muscles != b->n_muscles || a->indices.fatigue_s != b->indices.fatigue_s ||
        a->indices.activation_s != b->indices.activation_s ||
        a->verification.max_relative_moment_error != b->verification.max_relative_moment_error)
        return false;
    size_t n = sizeof(double) * (size_t)a->n_samples;
    for (int i = 0; i < a->n_muscles; i++)
        if (memcmp(a->muscles[i].active, b->muscles[i].active, n) != 0 ||
            memcmp(a->muscles[i].fatigued, b->muscles[i].fatigued, n) != 0 ||
            memcmp(a->muscles[i].force_n, b->muscles[i].force_n, n) != 0)
            return false;
    return memcmp(a->moment_residual_nm, b->moment_residual_nm, n) == 0;
}

/* Moment arms as functions of the elbow angle (docs/model.md, "Moment arms and posture"):
 * evaluated once per request, so a polynomial centred on 90 deg whose constant is Table 1's
 * arm gives the paper scenario to the last bit, and at another angle the solve equals the one
 * with the constant arms R(theta) given directly. The elbow-flexors preset's own functions
 * (Pigeon et al. 1996) give Table 1's constants at 90 deg, so the same solve there. */
static void test_posture(void)
{
    static const double slope[3][3] = {
        {1.1e-4, -1.2e-5, 0}, {6e-5, -4e-6, 2e-8}, {4.2e-4, -1e-6, 0}};
    const struct myo_preset *pre = myo_preset_find("elbow-flexors");
    for (int i = 0; i < pre->n_muscles; i++)
        CHECK(pre->muscles[i].arm.n_coef == 4 &&
              myo_muscle_moment_arm_m(&pre->muscles[i], 90.0) == pre->muscles[i].moment_arm_m);
    enum myo_objective_kind kinds[2] = {MYO_OBJECTIVE_ACTIVATION, MYO_OBJECTIVE_FATIGUE};
    /* under valgrind activation only: the arms take the same path whatever the objective */
    for (int k = 0; k < (under_valgrind() ? 1 : 2); k++) {
        struct myo_problem p, q;
        struct myo_result rp, rq;
        struct myo_error e;
        paper(&p, kinds[k], k == 0 ? 20.0 : 5.0);
        if (k == 1)
            p.discretization.intervals = 50;
        struct myo_problem preset = p; /* the preset's own arms, Pigeon et al.'s functions */
        for (int i = 0; i < 3; i++)
            p.muscles[i].arm.n_coef = 0; /* Table 1's constants */
        q = p;
        for (int i = 0; i < 3; i++) {
            struct myo_moment_arm_fn *f = &q.muscles[i].arm;
            f->n_coef = 4;
            f->coef_m[0] = p.muscles[i].moment_arm_m;
            memcpy(&f->coef_m[1], slope[i], sizeof slope[i]);
            f->radians = false;
            f->origin = 90.0;
            f->range_lo = 20.0;
            f->range_hi = 160.0;
            q.muscles[i].moment_arm_m = 0.0; /* ignored: the function gives the arm */
        }
        CHECK(myo_solve(&p, NULL, &rp, &e) == MYO_OK);
        CHECK(myo_solve(&q, NULL, &rq, &e) == MYO_OK);
        CHECK(rp.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(same_result(&rp, &rq));
        myo_result_deinit(&rq);
        /* the preset at its 90 deg: its functions give Table 1's arms, the same solve */
        CHECK(myo_solve(&preset, NULL, &rq, &e) == MYO_OK);
        CHECK(same_result(&rp, &rq));
        myo_result_deinit(&rp);
        myo_result_deinit(&rq);
        /* 120 deg: the arms R(120) given as constants, the same solve */
        p.load.elbow_angle_deg = q.load.elbow_angle_deg = 120.0;
        for (int i = 0; i < 3; i++) {
            double x = 30.0;
            p.muscles[i].moment_arm_m = q.muscles[i].arm.coef_m[0] +
                                        x * (slope[i][0] + x * (slope[i][1] + x * slope[i][2]));
            CHECK_CLOSE(myo_muscle_moment_arm_m(&q.muscles[i], 120.0), p.muscles[i].moment_arm_m,
                        0.0, 1e-15);
            p.muscles[i].moment_arm_m = myo_muscle_moment_arm_m(&q.muscles[i], 120.0);
        }
        CHECK(myo_solve(&p, NULL, &rp, &e) == MYO_OK);
        CHECK(myo_solve(&q, NULL, &rq, &e) == MYO_OK);
        CHECK(rp.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(same_result(&rp, &rq));
        /* the demand w d sin(theta) and the arms both moved: the moment still meets it */
        CHECK_CLOSE(rq.demand_nm, 118.78 * 0.279 * sin(120.0 * M_PI / 180.0), 1e-12, 1e-12);
        CHECK(rq.verification.passed);
        myo_result_deinit(&rp);
        myo_result_deinit(&rq);
    }
}

/* Warm starts between neighbours (myo_solve_from, `myoshare sweep --warm-start`): without a
 * start, and where it does not apply (activation), exactly myo_solve(); for fatigue a plan
 * from a neighbour (another weight, another horizon: the plan stretched in normalised time)
 * starts a solve that ends optimal and verified, at an optimum of the request's own problem
 * (its objective within the spread of the local optima measured, a few per cent), and one
 * started from the problem's own optimum stays at it. Not the iterations: they are the
 * optimizer's path (docs/performance.md, "Sweeps", has the measurement). */
static void test_warm_start(void)
{
    struct myo_problem p, q;
    struct myo_result cold, warm, from;
    struct myo_error e;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 10.0);
    p.discretization.intervals = 60;
    CHECK(myo_solve(&p, NULL, &cold, &e) == MYO_OK);
    CHECK(myo_solve_from(&p, NULL, NULL, &warm, &e) == MYO_OK);
    CHECK(same_result(&cold, &warm));
    myo_result_deinit(&warm);
    q = p;
    q.load.weight_n = 110.0;
    CHECK(myo_solve(&q, NULL, &from, &e) == MYO_OK);
    CHECK(myo_solve_from(&p, &from, NULL, &warm, &e) == MYO_OK);
    CHECK(same_result(&cold, &warm)); /* activation: not applied */
    myo_result_deinit(&cold);
    myo_result_deinit(&warm);
    myo_result_deinit(&from);

    paper(&p, MYO_OBJECTIVE_FATIGUE, 10.0);
    p.discretization.intervals = 60;
    CHECK(myo_solve(&p, NULL, &cold, &e) == MYO_OK);
    CHECK(cold.solver.status == MYO_OUTCOME_OPTIMAL);
    /* under valgrind the stretched plan only (the interpolating path; ~10 s a solve there) */
    for (int c = under_valgrind() ? 1 : 0; c < (under_valgrind() ? 2 : 3); c++) {
        q = p;
        if (c == 0)
            q.load.weight_n = 110.0; /* the previous value of a weight grid */
        else if (c == 1)
            q.horizon_s = 9.0; /* of a horizon grid: the plan stretched by 10/9 */
        /* c == 2: the problem's own optimum */
        CHECK(myo_solve(&q, NULL, &from, &e) == MYO_OK);
        CHECK(from.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(myo_solve_from(&p, &from, NULL, &warm, &e) == MYO_OK);
        printf("fatigue from a neighbour (%s): %d it (cold %d), %.7f (cold %.7f)\n",
               c == 0   ? "110 N"
               : c == 1 ? "9 s"
                        : "itself",
               warm.solver.iterations, cold.solver.iterations, warm.solver.objective,
               cold.solver.objective);
        CHECK(warm.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(warm.verification.passed);
        CHECK(fabs(warm.time_s[warm.n_samples - 1] - 10.0) < 1e-12);
        check_invariants(&warm, 1e-6);
        CHECK_CLOSE(warm.solver.objective, cold.solver.objective, 0.0, c == 2 ? 1e-4 : 0.03);
        myo_result_deinit(&warm);
        myo_result_deinit(&from);
    }
    myo_result_deinit(&cold);
}

int main(void)
{
    test_paper_direction();
    test_posture();
    test_warm_start();
    test_static_and_endurance();
    test_cancel_and_limits();
    test_rest_and_output_grid();
    test_mesh_sequencing();
    test_midpoint_fallback();
    test_stimulation_limits();
    test_stimulation_schedule();
    test_given_state();
    test_endurance();
    test_linear_solvers();
    test_ipopt_derivative_checker();
    test_ipopt_timers();
    CHECK_DONE();
}
