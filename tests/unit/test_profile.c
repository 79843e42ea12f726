/* tests/unit/test_profile.c — task profiles (load.profile, issue #17 item 3): validation with
 * pointers, the grid's node at every load step, the demand at a step, a one-phase profile
 * against the constant hold, the recovery of a rest phase against the closed form of the
 * model's rest dynamics, and the exact re-simulation of every loaded phase for both
 * objectives, the static strategy, both recruitment orders and every initial state. */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "nlp_check.h"
#include "model/model.h"
#include "model/trajectory.h"
#include "myoshare/codec.h"
#include "myoshare/solve.h"
#include "transcribe/collocation.h"

static void preset(struct myo_problem *p, enum myo_objective_kind kind, double horizon, int n)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    p->objective.kind = kind;
    p->horizon_s = horizon;
    p->discretization.intervals = n;
    p->solver.time_limit_s = 600.0; /* valgrind */
}

static void phase(struct myo_problem *p, double duration_s, double fraction)
{
    struct myo_phase *ph = &p->profile.phases[p->profile.n_phases++];
    ph->duration_s = duration_s;
    ph->fraction = fraction;
    ph->by_fraction = true;
}

/* "on_s on, off_s off", repeated */
static void duty(struct myo_problem *p, double on_s, double off_s)
{
    p->profile.n_phases = 0;
    phase(p, on_s, 1.0);
    phase(p, off_s, 0.0);
    p->profile.repeat = true;
}

/* validates p and checks that the first error has this pointer and code */
static void expect_error(const struct myo_problem *p, const char *pointer, enum myo_status code)
{
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    enum myo_status rc = myo_problem_validate(p, NULL, &errors);
    CHECK(rc == code);
    CHECK(errors.count >= 1);
    if (errors.count >= 1 && strcmp(errors.items[0].pointer, pointer) != 0) {
        fprintf(stderr, "  expected %s, got %s: %s\n", pointer, errors.items[0].pointer,
                errors.items[0].message);
        CHECK(!"pointer");
    }
}

static void test_validation(void)
{
    struct myo_problem p;
    struct myo_error_list errors;
    preset(&p, MYO_OBJECTIVE_FATIGUE, 30.0, 300);
    duty(&p, 5.0, 5.0);
    memset(&errors, 0, sizeof errors);
    CHECK(myo_problem_validate(&p, NULL, &errors) == MYO_OK);

    p.profile.phases[1].duration_s = 0.0;
    expect_error(&p, "/load/profile/phases/1/duration_s", MYO_E_INVALID);
    p.profile.phases[1].duration_s = -5.0;
    expect_error(&p, "/load/profile/phases/1/duration_s", MYO_E_INVALID);
    p.profile.phases[1].duration_s = NAN;
    expect_error(&p, "/load/profile/phases/1/duration_s", MYO_E_INVALID);
    p.profile.phases[1].duration_s = 5.0;
    p.profile.phases[0].fraction = 1.5;
    expect_error(&p, "/load/profile/phases/0/fraction", MYO_E_INVALID);
    p.profile.phases[0].fraction = INFINITY;
    expect_error(&p, "/load/profile/phases/0/fraction", MYO_E_INVALID);
    p.profile.phases[0].fraction = 1.0;
    p.profile.phases[1].by_fraction = false;
    p.profile.phases[1].weight_n = -1.0;
    expect_error(&p, "/load/profile/phases/1/weight_n", MYO_E_INVALID);
    p.profile.phases[1].weight_n = 0.0;
    memset(&errors, 0, sizeof errors);
    CHECK(myo_problem_validate(&p, NULL, &errors) == MYO_OK);

    /* longer than the configured limits: one phase, and all of them */
    p.profile.phases[0].duration_s = 4000.0;
    expect_error(&p, "/load/profile/phases/0/duration_s", MYO_E_LIMIT);
    p.profile.phases[0].duration_s = 3000.0;
    p.profile.phases[1].duration_s = 3000.0;
    expect_error(&p, "/load/profile/phases", MYO_E_LIMIT);
    /* too many phases for the configured limit (64 by default) */
    duty(&p, 5.0, 5.0);
    for (int j = 2; j < 65; j++)
        phase(&p, 1.0, 0.5);
    expect_error(&p, "/load/profile/phases", MYO_E_LIMIT);

    /* without repeat the phases must cover the horizon */
    duty(&p, 5.0, 5.0);
    p.profile.repeat = false;
    expect_error(&p, "/load/profile/phases", MYO_E_INVALID);
    /* too many load steps for the grid: 0.1 s phases, 300 steps in 30 s on 300 intervals */
    duty(&p, 0.05, 0.05);
    expect_error(&p, "/discretization/intervals", MYO_E_LIMIT);
    /* from rest, the ramp inside the first (loaded) phase */
    duty(&p, 5.0, 5.0);
    p.initial_state.kind = MYO_INITIAL_REST;
    p.initial_state.ramp_s = 6.0;
    expect_error(&p, "/initial_state/ramp_s", MYO_E_INVALID);
    p.initial_state.ramp_s = 1.0;
    memset(&errors, 0, sizeof errors);
    CHECK(myo_problem_validate(&p, NULL, &errors) == MYO_OK);
    /* what does not take a profile: the Fourier series */
    p.initial_state.kind = MYO_INITIAL_HOLDING;
    p.objective.kind = MYO_OBJECTIVE_ACTIVATION;
    p.discretization.method = MYO_METHOD_FOURIER;
    expect_error(&p, "/load/profile", MYO_E_UNSUPPORTED);
    p.discretization.method = MYO_METHOD_COLLOCATION;
    p.objective.kind = MYO_OBJECTIVE_ENDURANCE;
    memset(&errors, 0, sizeof errors);
    CHECK(myo_problem_validate(&p, NULL, &errors) == MYO_OK);
}

static void decode_expect(const char *json, const char *pointer)
{
    struct myo_problem p;
    struct myo_error_list errors;
    memset(&errors, 0, sizeof errors);
    enum myo_status rc = myo_codec_decode_request(json, strlen(json), NULL, &p, &errors);
    CHECK(rc != MYO_OK);
    CHECK(errors.count >= 1);
    if (errors.count >= 1 && strcmp(errors.items[0].pointer, pointer) != 0) {
        fprintf(stderr, "  expected %s, got %s: %s\n", pointer, errors.items[0].pointer,
                errors.items[0].message);
        CHECK(!"pointer");
    }
}

static void test_codec(void)
{
    const char *ok = "{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                     "[{\"duration_s\": 5, \"fraction\": 1}, {\"duration_s\": 2.5, \"weight_n\": "
                     "60}, {\"duration_s\": 2.5, \"weight_n\": 0}], \"repeat\": true}}, "
                     "\"objective\": {\"kind\": \"fatigue\"}, \"horizon_s\": 30}";
    struct myo_problem p, q;
    struct myo_error_list errors;
    struct myo_error err;
    memset(&errors, 0, sizeof errors);
    CHECK(myo_codec_decode_request(ok, strlen(ok), NULL, &p, &errors) == MYO_OK);
    CHECK(p.profile.n_phases == 3 && p.profile.repeat);
    CHECK(p.profile.phases[0].by_fraction && p.profile.phases[0].fraction == 1.0);
    CHECK(!p.profile.phases[1].by_fraction && p.profile.phases[1].weight_n == 60.0);
    CHECK_CLOSE(myo_phase_weight_n(&p, 0), 118.78, 0, 1e-15);
    /* the canonical request round-trips the profile */
    char *text = myo_codec_encode_request(&p, &err);
    CHECK(text != NULL);
    if (text != NULL) {
        memset(&errors, 0, sizeof errors);
        CHECK(myo_codec_decode_request(text, strlen(text), NULL, &q, &errors) == MYO_OK);
        CHECK(memcmp(&p, &q, sizeof p) == 0);
        free(text);
    }
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                  "[{\"duration_s\": 5, \"fraction\": 1, \"weight_n\": 3}]}}, \"objective\": "
                  "{\"kind\": \"fatigue\"}, \"horizon_s\": 5}",
                  "/load/profile/phases/0/fraction");
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                  "[{\"duration_s\": 5}]}}, \"objective\": {\"kind\": \"fatigue\"}, "
                  "\"horizon_s\": 5}",
                  "/load/profile/phases/0/weight_n");
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": []}}, "
                  "\"objective\": {\"kind\": \"fatigue\"}, \"horizon_s\": 5}",
                  "/load/profile/phases");
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                  "[{\"duration_s\": 5, \"fraction\": 1}], \"repeat\": 1}}, \"objective\": "
                  "{\"kind\": \"fatigue\"}, \"horizon_s\": 5}",
                  "/load/profile/repeat");
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                  "[{\"duration_s\": 5, \"fraction\": 1}], \"cycles\": 2}}, \"objective\": "
                  "{\"kind\": \"fatigue\"}, \"horizon_s\": 5}",
                  "/load/profile/cycles");
    decode_expect("{\"preset\": \"elbow-flexors\", \"load\": {\"profile\": {\"phases\": "
                  "[{\"duration_s\": 1, \"fraction\": 1}]}}, \"objective\": "
                  "{\"kind\": \"fatigue\"}, \"horizon_s\": 5}",
                  "/load/profile/phases");
}

/* Every load step and transition end is a node; the demand at a step is the ending phase's
 * unless that is a rest; the ramp and the horizon's end. */
static void test_grid_and_demand(void)
{
    struct myo_problem p;
    struct myo_traj t;
    struct myo_error e;
    preset(&p, MYO_OBJECTIVE_FATIGUE, 30.0, 60);
    duty(&p, 5.0, 5.0);
    double d = myo_model_demand_nm(&p.load);
    CHECK(myo_traj_init(&t, 3, 60, &e) == MYO_OK);
    myo_traj_problem_grid(&t, &p);
    for (int s = 1; s < 6; s++) {
        bool found = false;
        for (int k = 0; k <= 60; k++)
            found = found || t.t[k] == 5.0 * s;
        CHECK(found);
    }
    for (int k = 0; k < 60; k++)
        CHECK(t.t[k + 1] > t.t[k]);
    CHECK(t.t[60] == 30.0);
    for (int k = 0; k < 60 * 3; k++)
        CHECK(t.drive[k] == 0.0); /* the scratch is left zero */
    CHECK_CLOSE(myo_demand_at(&p, 0.0), d, 0, 1e-15);
    CHECK_CLOSE(myo_demand_at(&p, 5.0), d, 0, 1e-15);  /* the loaded phase is closed */
    CHECK(myo_demand_at(&p, 7.0) == 0.0);              /* rest */
    CHECK_CLOSE(myo_demand_at(&p, 10.0), d, 0, 1e-15); /* the next load, closed on the left */
    CHECK(myo_demand_at(&p, 30.0) == 0.0);             /* the step at the horizon is not in it */
    double lo, hi, ref;
    CHECK(!myo_demand_range(&p, 6.0, 6.5, &lo, &hi, &ref)); /* a rest has no band */
    CHECK(myo_demand_range(&p, 10.0, 10.5, &lo, &hi, &ref) && lo == hi && ref == hi);
    CHECK(myo_profile_segment_count(&p, 30.0) == 6.0);
    myo_traj_deinit(&t);

    /* two loads: a transition of MYO_TRANSITION_S after each change, its end a node */
    p.profile.n_phases = 0;
    phase(&p, 4.0, 1.0);
    phase(&p, 4.0, 0.5);
    p.profile.repeat = true;
    p.horizon_s = 16.0;
    double b[16];
    int nb = myo_profile_breaks(&p, 16.0, b, 16);
    CHECK(nb == 6);
    if (nb == 6) {
        CHECK(b[0] == 4.0 && b[2] == 8.0 && b[4] == 12.0);
        CHECK_CLOSE(b[1], 4.0 + MYO_TRANSITION_S, 1e-15, 0);
        CHECK_CLOSE(b[3], 8.0 + MYO_TRANSITION_S, 1e-15, 0);
    }
    CHECK(myo_demand_range(&p, 4.0, 4.05, &lo, &hi, &ref));
    CHECK_CLOSE(lo, 0.5 * d, 0, 1e-15);
    CHECK_CLOSE(hi, d, 0, 1e-15);
    CHECK_CLOSE(ref, d, 0, 1e-15);
    CHECK(myo_demand_range(&p, 4.2, 4.3, &lo, &hi, &ref));
    CHECK_CLOSE(lo, 0.5 * d, 0, 1e-15);
    CHECK(lo == hi && ref == lo);

    /* durations that are not binary fractions: every break found again as a segment's start
     * or a transition's end, exactly (one formula for the step times) */
    p.profile.n_phases = 0;
    phase(&p, 0.3, 1.0);
    phase(&p, 0.7, 0.0);
    phase(&p, 0.1, 0.6);
    p.profile.repeat = true;
    p.horizon_s = 11.0;
    double many[64];
    nb = myo_profile_breaks(&p, 11.0, many, 64);
    /* per cycle: the steps at 0.3 and 1.0 s into it, and from the second cycle its start and
     * the end of the transition there (0.6 of the load, then all of it); the step at 11 s is
     * the horizon's */
    CHECK(nb == 38);
    for (int q = 0; q < nb && q < 64; q++) {
        double st, en, hf;
        myo_profile_segment_at(&p, many[q], &st, &en, &hf);
        CHECK(st == many[q] || hf == many[q]);
        if (q > 0)
            CHECK(many[q] > many[q - 1]);
    }

    /* from rest: the ramp's end a node, the demand rising over it */
    duty(&p, 5.0, 5.0);
    p.horizon_s = 20.0;
    p.initial_state.kind = MYO_INITIAL_REST;
    nb = myo_profile_breaks(&p, 20.0, b, 16);
    CHECK(nb == 4 && b[0] == 1.0 && b[1] == 5.0);
    CHECK_CLOSE(myo_demand_at(&p, 0.5), 0.5 * d, 0, 1e-12);
}

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)((*s >> 8) & 0xffff) / 65536.0;
}

/* The free tail (objective endurance with a profile): first and second derivatives against
 * central differences at a random point, the grid fixed up to the last load step (5 s) and T
 * in (5.5, 5.9); the rest's rows are free, the loads' rows those of their phase. */
static void test_free_tail_derivatives(void)
{
    struct myo_problem p;
    struct myo_traj grid;
    struct myo_colloc *c = NULL;
    int N = 24, n = 3;
    preset(&p, MYO_OBJECTIVE_ENDURANCE, 6.0, N);
    p.profile.n_phases = 0;
    phase(&p, 2.0, 1.0);
    phase(&p, 1.0, 0.0);
    phase(&p, 2.0, 0.7);
    phase(&p, 1.0, 0.6); /* a transition of 0.1 s at 5 s: the tail starts after it */
    CHECK(myo_traj_init(&grid, n, N, NULL) == MYO_OK);
    myo_traj_problem_grid(&grid, &p);
    double st, en, hold_from;
    myo_profile_segment_at(&p, 5.5, &st, &en, &hold_from);
    CHECK(st == 5.0 && hold_from == 5.0 + MYO_TRANSITION_S);
    bool node = false;
    for (int k = 0; k <= N; k++)
        node = node || grid.t[k] == hold_from;
    CHECK(node);
    CHECK(myo_colloc_new_free_tail(&p, &grid, hold_from, 6.0, &c, NULL) == MYO_OK);
    if (c != NULL) {
        const struct myo_nlp *nlp = myo_colloc_nlp(c);
        double *x = malloc(sizeof(double) * nlp->n), *lam = malloc(sizeof(double) * nlp->m);
        unsigned seed = 11;
        for (int j = 0; j < nlp->n; j++)
            x[j] = 0.1 + 0.3 * rnd(&seed);
        for (int k = 0; k < N; k++)
            for (int i = 0; i < n; i++)
                x[k * 3 * n + 2 * n + i] = 0.02 * (rnd(&seed) - 0.5);
        for (int j = 0; j < nlp->m; j++)
            lam[j] = rnd(&seed) - 0.5;
        x[3 * n * N + 2 * n] = 5.5 + 0.4 * rnd(&seed);
        check_nlp_derivatives(nlp, x, lam, 0.7, 1e-7, 1e-7, 1e-6);
        free(x), free(lam);
        myo_colloc_free(c);
    }
    myo_traj_deinit(&grid);
}

/* A profile of one phase is the constant hold: the same transcription, the same optimum. */
static void test_one_phase(void)
{
    const enum myo_objective_kind kinds[3] = {MYO_OBJECTIVE_ACTIVATION, MYO_OBJECTIVE_FATIGUE,
                                              MYO_OBJECTIVE_STATIC};
    for (int q = 0; q < 3; q++) {
        if (under_valgrind() && q == 1)
            continue;
        struct myo_problem a, b;
        struct myo_result ra, rb;
        struct myo_error e;
        preset(&a, kinds[q], 10.0, 60);
        b = a;
        b.profile.n_phases = 1;
        b.profile.phases[0].duration_s = 10.0;
        b.profile.phases[0].weight_n = a.load.weight_n; /* by weight */
        CHECK(myo_solve(&a, NULL, &ra, &e) == MYO_OK);
        CHECK(myo_solve(&b, NULL, &rb, &e) == MYO_OK);
        CHECK(ra.solver.status == rb.solver.status);
        CHECK(ra.n_samples == rb.n_samples);
        CHECK_CLOSE(rb.indices.fatigue_s, ra.indices.fatigue_s, 1e-12, 1e-6);
        CHECK_CLOSE(rb.indices.activation_s, ra.indices.activation_s, 1e-12, 1e-6);
        CHECK(rb.verification.passed);
        printf("one phase, %s: int Mf^3 %.6g / %.6g s, int a^3 %.6g / %.6g s\n",
               myo_objective_kind_str(kinds[q]), ra.indices.fatigue_s, rb.indices.fatigue_s,
               ra.indices.activation_s, rb.indices.activation_s);
        myo_result_deinit(&ra);
        myo_result_deinit(&rb);
    }
}

/* The muscles recover during a rest: once relaxed (Ma = 0), eq. (6) is dMf/dt = -kr Mf, so
 * Mf(t) = Mf(ta) exp(-kr (t - ta)); the optimum relaxes since any Ma > 0 adds fatigue and
 * activation. Both objectives, the re-simulation passing on the loaded phases. */
static void test_rest_recovers(void)
{
    for (int q = 0; q < 2; q++) {
        if (under_valgrind() && q == 1)
            continue;
        struct myo_problem p;
        struct myo_result r;
        struct myo_error e;
        preset(&p, q == 0 ? MYO_OBJECTIVE_FATIGUE : MYO_OBJECTIVE_ACTIVATION, 12.0, 120);
        duty(&p, 4.0, 4.0);
        p.output.sample_interval_s = 0.05;
        CHECK(myo_solve(&p, NULL, &r, &e) == MYO_OK);
        CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(r.verification.passed);
        CHECK(r.verification.max_relative_moment_error <= 0.01);
        double kr = p.muscles[0].fatigue.kr;
        /* the rest [4, 8]: relaxed on [4.5, 7.5] */
        int ja = (int)lround(4.5 / 0.05), jb = (int)lround(7.5 / 0.05);
        for (int i = 0; i < 3; i++) {
            const struct myo_muscle_series *s = &r.muscles[i];
            double ma_max = 0.0;
            for (int j = ja; j <= jb; j++)
                ma_max = fmax(ma_max, s->active[j]);
            CHECK(ma_max < 1e-4);
            double dt = r.time_s[jb] - r.time_s[ja];
            /* with Ma <= 1e-4 the kf Ma term moves Mf by at most kf 1e-4 dt */
            CHECK_CLOSE(s->fatigued[jb], s->fatigued[ja] * exp(-kr * dt), 0.016 * 1e-4 * dt, 1e-6);
            CHECK(s->fatigued[jb] < s->fatigued[ja] || s->fatigued[ja] == 0.0);
            printf("%s, rest: %s Mf %.6f -> %.6f (closed form %.6f), Ma <= %.2g\n",
                   myo_objective_kind_str(p.objective.kind), s->name, s->fatigued[ja],
                   s->fatigued[jb], s->fatigued[ja] * exp(-kr * dt), ma_max);
        }
        /* the loaded phases: the moment at every sample within 1 % of the demand */
        double d = myo_model_demand_nm(&p.load);
        for (int j = 0; j < r.n_samples; j++) {
            double t = r.time_s[j];
            if (fmod(t, 8.0) <= 4.0 + 1e-9)
                CHECK(fabs(r.moment_residual_nm[j]) <= 0.01 * d);
        }
        myo_result_deinit(&r);
    }
}

/* A profile that changes the load, from rest, given, holding, normal and reverse order:
 * every answer re-simulated within the band on its loaded phases. */
static void test_orders_and_starts(void)
{
    for (int c = 0; c < 6; c++) {
        if (under_valgrind() && c % 2 == 1)
            continue;
        struct myo_problem p;
        struct myo_result r;
        struct myo_error e;
        enum myo_objective_kind kind = c < 2   ? MYO_OBJECTIVE_STATIC
                                       : c < 4 ? MYO_OBJECTIVE_ACTIVATION
                                               : MYO_OBJECTIVE_FATIGUE;
        preset(&p, kind, 9.0, 120);
        p.profile.n_phases = 0;
        phase(&p, 3.0, 0.8);
        phase(&p, 2.0, 0.0);
        phase(&p, 2.0, 1.0);
        phase(&p, 2.0, 0.5);
        for (int i = 0; i < 3; i++)
            p.muscles[i].recruitment.order = c % 2 ? MYO_RECRUIT_REVERSE : MYO_RECRUIT_NORMAL;
        enum myo_initial_kind init = (enum myo_initial_kind)(c % 3);
        p.initial_state.kind = init;
        if (init == MYO_INITIAL_GIVEN) {
            p.initial_state.n_given = 3;
            for (int i = 0; i < 3; i++) {
                p.initial_state.ma[i] = 0.05;
                p.initial_state.mf[i] = 0.1;
                p.initial_state.mr[i] = 0.85;
            }
        }
        CHECK(myo_solve(&p, NULL, &r, &e) == MYO_OK);
        printf("%s, %s, %s: %s, int Mf^3 %.5g s, verification %s\n", myo_objective_kind_str(kind),
               myo_recruitment_order_str(p.muscles[0].recruitment.order),
               myo_initial_kind_str(init), myo_outcome_str(r.solver.status), r.indices.fatigue_s,
               r.verification.message);
        CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL);
        CHECK(r.verification.passed);
        /* the given state is where it starts */
        if (init == MYO_INITIAL_GIVEN)
            CHECK_CLOSE(r.muscles[0].fatigued[0], 0.1, 1e-12, 0);
        /* fatigue recovers in the rest [3, 5] once relaxed */
        int j3 = -1, j5 = -1;
        for (int j = 0; j < r.n_samples; j++) {
            if (j3 < 0 && r.time_s[j] >= 3.5)
                j3 = j;
            if (j5 < 0 && r.time_s[j] >= 4.5)
                j5 = j;
        }
        if (kind != MYO_OBJECTIVE_STATIC && j3 >= 0 && j5 >= 0)
            for (int i = 0; i < 3; i++)
                CHECK(r.muscles[i].fatigued[j5] <= r.muscles[i].fatigued[j3] + 1e-12);
        myo_result_deinit(&r);
    }
}

/* Objective endurance with a profile: how long "2 s on, 2 s off" of 170 N can be followed
 * (continuously: 9.56 s, docs/reproduction.md). The plan holds the band up to endurance_s in
 * the re-simulation; a fixed-horizon fatigue solve is optimal at 0.99 x and infeasible at
 * 1.01 x endurance_s; the answer does not move with the upper bound. */
static double endurance_of(double horizon, struct myo_result *r)
{
    struct myo_problem p;
    struct myo_error e;
    preset(&p, MYO_OBJECTIVE_ENDURANCE, horizon, 100);
    p.load.weight_n = 170.0;
    duty(&p, 2.0, 2.0);
    CHECK(myo_solve(&p, NULL, r, &e) == MYO_OK);
    printf("endurance, 2 s on / 2 s off at 170 N, bound %g s: %s, %s; static %.4g s\n", horizon,
           myo_outcome_str(r->solver.status), r->solver.message, r->static_endurance_s);
    return r->endurance_reached ? r->endurance_s : -1.0;
}

static void test_endurance(void)
{
    struct myo_result r;
    double E = endurance_of(30.0, &r);
    CHECK(r.solver.status == MYO_OUTCOME_OPTIMAL);
    CHECK(r.endurance_reached);
    CHECK(r.static_endurance_reached && E >= r.static_endurance_s);
    /* intermittent work lasts longer than the 9.56 s continuous hold, in wall time */
    CHECK(E > 2.0 * 9.56 * 0.8 && E < 30.0);
    CHECK(r.verification.passed);
    CHECK(r.verification.max_relative_moment_error <= 0.01);
    CHECK_CLOSE(r.time_s[r.n_samples - 1], E, 1e-9, 1e-9);
    /* it ends in a loaded phase: a rest is always followed */
    CHECK(fmod(E, 4.0) > 0.0 && fmod(E, 4.0) <= 2.0);
    myo_result_deinit(&r);
    if (under_valgrind())
        return;
    struct myo_result r2;
    double E2 = endurance_of(60.0, &r2);
    CHECK_CLOSE(E2, E, 0, 1e-3);
    myo_result_deinit(&r2);
    for (int side = 0; side < 2; side++) {
        struct myo_problem p;
        struct myo_error e;
        preset(&p, MYO_OBJECTIVE_FATIGUE, (side == 0 ? 0.99 : 1.01) * E, 100);
        p.load.weight_n = 170.0;
        duty(&p, 2.0, 2.0);
        CHECK(myo_solve(&p, NULL, &r, &e) == MYO_OK);
        printf("fatigue at %.4g s: %s, %s\n", p.horizon_s, myo_outcome_str(r.solver.status),
               r.solver.message);
        CHECK(r.solver.status == (side == 0 ? MYO_OUTCOME_OPTIMAL : MYO_OUTCOME_INFEASIBLE));
        CHECK(r.verification.passed);
        /* past the limit the answer is the same endurance and the plan up to it */
        if (side == 1) {
            CHECK(r.endurance_reached);
            CHECK_CLOSE(r.endurance_s, E, 0, 1e-3);
            CHECK_CLOSE(r.time_s[r.n_samples - 1], r.endurance_s, 1e-9, 1e-9);
        }
        myo_result_deinit(&r);
    }
}

int main(void)
{
    test_validation();
    test_codec();
    test_grid_and_demand();
    test_free_tail_derivatives();
    test_one_phase();
    test_rest_recovers();
    test_orders_and_starts();
    test_endurance();
    CHECK_DONE();
}
