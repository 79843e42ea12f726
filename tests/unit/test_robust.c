/* tests/unit/test_robust.c — the fatigue objective converges to `optimal` from the default
 * initial guess for 3 to 10 muscles and horizons from 5 s to close to the endurance limit, and
 * past the limit answers `infeasible` quickly (issue #2, "Robustness"). The muscle sets are
 * generated deterministically: strengths and moment arms spread over the physiological range,
 * scaled so that fresh muscles can produce twice the paper's demand, like the preset. */
#include <stdio.h>

#include "check.h"
#include "myoshare/solve.h"

static void generated(struct myo_problem *p, int n, double horizon)
{
    myo_problem_default(p);
    p->n_muscles = n;
    double cap = 0.0;
    for (int i = 0; i < n; i++) {
        struct myo_muscle *m = &p->muscles[i];
        myo_muscle_default(m);
        snprintf(m->name, sizeof m->name, "M%d", i);
        m->f0max_n = 200.0 + 600.0 * (1.0 + 0.9 * sin(1.7 * i + 0.3)) / 1.9;
        m->moment_arm_m = 0.02 + 0.05 * (0.5 + 0.5 * cos(2.3 * i));
        if (i % 3 == 2)
            m->recruitment.order = MYO_RECRUIT_REVERSE;
        cap += m->f0max_n * m->moment_arm_m;
    }
    p->load = (struct myo_load){118.78, 0.279, 1.052, 90.0};
    for (int i = 0; i < n; i++)
        p->muscles[i].f0max_n *= 2.0 * 118.78 * 0.279 / cap;
    p->objective.kind = MYO_OBJECTIVE_FATIGUE;
    p->horizon_s = horizon;
}

static void solve_expect(const struct myo_problem *p, enum myo_outcome want, const char *what)
{
    struct myo_result r;
    struct myo_error e;
    CHECK(myo_solve(p, NULL, &r, &e) == MYO_OK);
    printf("%-28s %-10s %4d it %6.2f s  cont. moment error %.2e\n", what,
           myo_outcome_str(r.solver.status), r.solver.iterations, r.solver.wall_time_s,
           r.verification.max_relative_moment_error);
    CHECK(r.solver.status == want);
    if (want == MYO_OUTCOME_OPTIMAL)
        CHECK(r.verification.passed);
    else
        CHECK(r.endurance_reached);
    myo_result_deinit(&r);
}

int main(void)
{
    struct myo_problem p;
    static const int ns[] = {3, 5, 10};
    static const double hs[] = {5.0, 20.0};
    char what[64];
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 2; b++) {
            generated(&p, ns[a], hs[b]);
            if (ns[a] == 10)
                p.discretization.intervals = 150;
            snprintf(what, sizeof what, "%d muscles, %.0f s", ns[a], hs[b]);
            solve_expect(&p, MYO_OUTCOME_OPTIMAL, what);
        }
    }
    /* the preset close to its limit (about 24.5 s) and past it */
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &p);
    p.objective.kind = MYO_OBJECTIVE_FATIGUE;
    p.horizon_s = 24.0;
    solve_expect(&p, MYO_OUTCOME_OPTIMAL, "elbow-flexors, 24 s");
    p.horizon_s = 26.0;
    solve_expect(&p, MYO_OUTCOME_INFEASIBLE, "elbow-flexors, 26 s");
    generated(&p, 5, 30.0);
    solve_expect(&p, MYO_OUTCOME_INFEASIBLE, "5 muscles, 30 s");
    CHECK_DONE();
}
