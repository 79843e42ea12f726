/* tests/unit/test_fourier_solve.c — the paper's method end to end through myo_solve(): the
 * paper scenario (preset elbow-flexors and its load, 20 s, order 5, 300 intervals) for both
 * objectives, checked on the re-simulated result (u in [0, 1], Ma + Mr + Mf = 1, eq. 14 in
 * continuous time) and for the paper's direction (Table 2: minimising fatigue gives less
 * fatigue and more activation than minimising activation); the same from rest; and a horizon
 * past the endurance limit (~24.5 s for the preset), which must come back infeasible.
 *
 * No outcome here depends on the machine's speed: every solve has the largest time limit
 * (600 s, 100-1000x what it takes in the plain and ASan builds, with the machine loaded or
 * not). Under valgrind (the test setup sets MYO_TEST_VALGRIND) the infeasible case is left out:
 * Ipopt needs about 120 iterations to give up on it, which valgrind makes 600 s and more, and
 * the code paths it runs are those of the other cases (the ASan build runs it whole). */
#include <string.h>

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
    p->discretization.method = MYO_METHOD_FOURIER;
    p->discretization.order = 5;
    p->discretization.intervals = 300;
}

static void check_result(const struct myo_result *r, const char *what)
{
    printf("%-22s %-10s %4d iterations %6.3f s  fatigue_s %.5f  activation_s %.4f\n"
           "%22s %s\n",
           what, myo_outcome_str(r->solver.status), r->solver.iterations, r->solver.wall_time_s,
           r->indices.fatigue_s, r->indices.activation_s, "", r->verification.message);
    CHECK(r->solver.status == MYO_OUTCOME_OPTIMAL || r->solver.status == MYO_OUTCOME_ACCEPTABLE);
    CHECK(strcmp(r->solver.method, "fourier") == 0);
    CHECK(r->solver.intervals == 300 && r->solver.refinements == 0);
    CHECK(r->n_samples == 301 && r->n_muscles == 3);
    for (int i = 0; i < r->n_muscles; i++) {
        const struct myo_muscle_series *s = &r->muscles[i];
        for (int j = 0; j < r->n_samples; j++) {
            CHECK(s->excitation[j] >= 0.0 && s->excitation[j] <= 1.0);
            CHECK_CLOSE(s->active[j] + s->resting[j] + s->fatigued[j], 1.0, 1e-9, 0);
        }
    }
    CHECK(r->verification.max_relative_moment_error <= 0.015);
    CHECK(r->verification.passed);
    CHECK(r->verification.max_partition_error <= 1e-9);
    CHECK(!r->endurance_reached);
    /* the objective reported is the request's, of the re-simulated trajectory */
    CHECK(r->solver.objective == r->indices.fatigue_s ||
          r->solver.objective == r->indices.activation_s);
}

static void check_paper(enum myo_initial_kind init)
{
    struct myo_problem p;
    struct myo_result ra, rf;
    struct myo_error e;
    const char *tag = init == MYO_INITIAL_REST ? "from rest" : "holding";
    char what[64];
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
    p.initial_state.kind = init;
    CHECK(myo_solve(&p, NULL, &ra, &e) == MYO_OK);
    snprintf(what, sizeof what, "activation, %s", tag);
    check_result(&ra, what);
    CHECK(ra.solver.objective == ra.indices.activation_s);
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    p.initial_state.kind = init;
    CHECK(myo_solve(&p, NULL, &rf, &e) == MYO_OK);
    snprintf(what, sizeof what, "fatigue, %s", tag);
    check_result(&rf, what);
    CHECK(rf.solver.objective == rf.indices.fatigue_s);
    /* the paper's direction (Table 2) */
    CHECK(rf.indices.fatigue_s < ra.indices.fatigue_s);
    CHECK(rf.indices.activation_s > ra.indices.activation_s);
    if (init == MYO_INITIAL_HOLDING) {
        /* solver.moment_band is the series' band too: the activation optimum rides the
         * default 0.2 % (measured 2.0e-3, index 8.3823); at 0.05 % it is held to 0.05 % and the
         * index rises towards the collocation's exact 8.3909 (measured 8.3895) */
        struct myo_result rt;
        CHECK(ra.verification.max_relative_moment_error > 1e-3);
        paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
        p.solver.moment_band = 5e-4;
        CHECK(myo_solve(&p, NULL, &rt, &e) == MYO_OK);
        check_result(&rt, "activation, band 5e-4");
        CHECK(rt.verification.max_relative_moment_error <= 5.5e-4);
        CHECK(rt.indices.activation_s > ra.indices.activation_s);
        CHECK(rt.indices.activation_s < 8.3909 * (1.0 + 1e-4));
        myo_result_deinit(&rt);
    }
    myo_result_deinit(&ra);
    myo_result_deinit(&rf);
}

/* Samples at 0.1 s come from the same simulation as the grid samples (t = 10 s is both). */
static void check_sampling(void)
{
    struct myo_problem p;
    struct myo_result rg, rs;
    struct myo_error e;
    paper(&p, MYO_OBJECTIVE_ACTIVATION, 20.0);
    CHECK(myo_solve(&p, NULL, &rg, &e) == MYO_OK);
    p.output.sample_interval_s = 0.1;
    CHECK(myo_solve(&p, NULL, &rs, &e) == MYO_OK);
    CHECK(rs.n_samples == 201);
    CHECK_CLOSE(rs.time_s[100], 10.0, 1e-12, 0);
    CHECK_CLOSE(rg.time_s[150], 10.0, 1e-12, 0);
    for (int i = 0; i < 3; i++) {
        CHECK_CLOSE(rs.muscles[i].active[100], rg.muscles[i].active[150], 1e-8, 0);
        CHECK_CLOSE(rs.muscles[i].fatigued[100], rg.muscles[i].fatigued[150], 1e-8, 0);
        CHECK_CLOSE(rs.muscles[i].excitation[200], rg.muscles[i].excitation[300], 1e-12, 0);
    }
    CHECK_CLOSE(rs.indices.fatigue_s, rg.indices.fatigue_s, 1e-10, 0);
    myo_result_deinit(&rg);
    myo_result_deinit(&rs);
}

static void check_infeasible(void)
{
    struct myo_problem p;
    struct myo_result r;
    struct myo_error e;
    paper(&p, MYO_OBJECTIVE_FATIGUE, 26.0);
    CHECK(myo_solve(&p, NULL, &r, &e) == MYO_OK);
    printf("%-22s %-10s %4d iterations %6.3f s  endurance %.2f s\n%22s %s\n", "fatigue, 26 s",
           myo_outcome_str(r.solver.status), r.solver.iterations, r.solver.wall_time_s,
           r.endurance_s, "", r.solver.message);
    CHECK(r.solver.status == MYO_OUTCOME_INFEASIBLE);
    CHECK(r.endurance_reached);
    CHECK(r.endurance_s > 20.0 && r.endurance_s < 26.0);
    CHECK(r.n_samples == 301); /* the trajectories are still returned, re-simulated */
    myo_result_deinit(&r);
}

static int cancel_at_3(const struct myo_progress *progress, void *user)
{
    int *calls = user;
    (*calls)++;
    return progress->iteration >= 3;
}

/* The progress hook sees the iterations and can cancel; the result is still returned. */
static void check_cancel(void)
{
    struct myo_problem p;
    struct myo_result r;
    struct myo_error e;
    int calls = 0;
    struct myo_solve_hooks hooks = {cancel_at_3, &calls};
    paper(&p, MYO_OBJECTIVE_FATIGUE, 20.0);
    CHECK(myo_solve(&p, &hooks, &r, &e) == MYO_OK);
    CHECK(r.solver.status == MYO_OUTCOME_CANCELLED);
    CHECK(calls == 4);
    CHECK(r.n_samples == 301 && r.time_s != NULL);
    myo_result_deinit(&r);
}

int main(void)
{
    check_paper(MYO_INITIAL_HOLDING);
    check_paper(MYO_INITIAL_REST);
    check_sampling();
    if (!under_valgrind())
        check_infeasible();
    else
        printf("fatigue, 26 s: left out under valgrind (see the top of this file)\n");
    check_cancel();
    CHECK_DONE();
}
