/* tests/unit/test_problem.c — problem defaults, presets and every validation rule. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "myoshare/problem.h"

/* The elbow-flexors preset, 20 s, every other field at its default: valid. */
static void valid(struct myo_problem *p)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    for (int i = 0; i < p->n_muscles; i++)
        p->muscles[i].arm.n_coef = 0; /* Table 1's constant arms: the rules of moment_arm_m */
    p->horizon_s = 20.0;
}

static int find(const struct myo_error_list *l, const char *pointer, enum myo_status code)
{
    for (int i = 0; i < l->count; i++)
        if (strcmp(l->items[i].pointer, pointer) == 0 && l->items[i].code == code)
            return i;
    return -1;
}

static void dump(const struct myo_error_list *l)
{
    for (int i = 0; i < l->count; i++)
        fprintf(stderr, "    [%d] %s %s: %s\n", i, myo_status_str(l->items[i].code),
                l->items[i].pointer, l->items[i].message);
}

/* Validation gives exactly one error, at pointer with code, and returns code. */
static void expect_one(const struct myo_problem *p, const struct myo_limits *lim,
                       const char *pointer, enum myo_status code, int line)
{
    struct myo_error_list l = {0};
    enum myo_status st = myo_problem_validate(p, lim, &l);
    if (st != code || l.count != 1 || find(&l, pointer, code) != 0) {
        fprintf(stderr, "line %d: expected one %s at %s, got %s:\n", line, myo_status_str(code),
                pointer, myo_status_str(st));
        dump(&l);
        check_failures++;
    } else if (strlen(l.items[0].message) < 5) {
        fprintf(stderr, "line %d: message too short: '%s'\n", line, l.items[0].message);
        check_failures++;
    }
}

#define CASE(ptr, code, ...)                                                                       \
    do {                                                                                           \
        struct myo_problem pb_;                                                                    \
        struct myo_limits lim_;                                                                    \
        valid(&pb_);                                                                               \
        myo_limits_default(&lim_);                                                                 \
        struct myo_problem *p = &pb_;                                                              \
        struct myo_limits *lim = &lim_;                                                            \
        (void)lim;                                                                                 \
        __VA_ARGS__;                                                                               \
        expect_one(p, lim, ptr, code, __LINE__);                                                   \
    } while (0)

#define OK_CASE(...)                                                                               \
    do {                                                                                           \
        struct myo_problem pb_;                                                                    \
        valid(&pb_);                                                                               \
        struct myo_problem *p = &pb_;                                                              \
        __VA_ARGS__;                                                                               \
        struct myo_error_list l_ = {0};                                                            \
        enum myo_status st_ = myo_problem_validate(p, NULL, &l_);                                  \
        if (st_ != MYO_OK) {                                                                       \
            fprintf(stderr, "line %d: expected valid:\n", __LINE__);                               \
            dump(&l_);                                                                             \
            check_failures++;                                                                      \
        }                                                                                          \
    } while (0)

static void test_defaults(void)
{
    struct myo_problem p;
    myo_problem_default(&p);
    CHECK(p.n_muscles == 0);
    CHECK(p.objective.exponent == 3);
    CHECK(p.objective.regularization == 1e-6);
    CHECK(p.horizon_s == 0.0);
    CHECK(p.discretization.method == MYO_METHOD_COLLOCATION);
    CHECK(p.discretization.intervals == 300);
    CHECK(p.discretization.order == 5);
    CHECK(p.discretization.omega0_rad_s == 0.0);
    CHECK(p.initial_state.kind == MYO_INITIAL_HOLDING);
    CHECK(p.initial_state.ramp_s == 1.0);
    CHECK(p.output.sample_interval_s == 0.0);
    CHECK(p.solver.tolerance == 1e-8);
    CHECK(p.solver.max_iterations == 3000);
    CHECK(p.solver.time_limit_s == 60.0);
    CHECK(p.solver.moment_band == 0.002);
    CHECK(p.solver.linear_solver == MYO_LINEAR_AUTO);
    CHECK(!p.solver.derivative_check);
    /* paper Table 1 */
    CHECK(p.load.weight_n == 118.78 && p.load.com_distance_m == 0.279);
    CHECK(p.load.inertia_kgm2 == 1.052 && p.load.elbow_angle_deg == 90.0);

    struct myo_muscle m;
    myo_muscle_default(&m);
    CHECK(m.fatigue.kf == 0.016 && m.fatigue.kr == 0.0024);
    CHECK(m.fatigue.ld == 60.0 && m.fatigue.lr == 60.0);
    CHECK(m.recruitment.order == MYO_RECRUIT_NORMAL);
    CHECK(m.recruitment.a == 0.5 && m.recruitment.b == 0.5);
    CHECK(m.fibre_length == 1.0 && m.fibre_velocity == 0.0);
    CHECK(m.max_excitation == 1.0);
    for (int i = 0; i < myo_preset_get(0)->n_muscles; i++)
        CHECK(myo_preset_get(0)->muscles[i].max_excitation == 1.0);
    CHECK(m.name[0] == '\0');

    struct myo_limits lim;
    myo_limits_default(&lim);
    CHECK(lim.max_muscles == 64 && lim.max_intervals == 20000);
    CHECK(lim.max_horizon_s == 3600.0 && lim.max_time_limit_s == 600.0);
    CHECK(lim.max_output_samples == 200001);

    /* no horizon: the only error */
    myo_preset_apply(myo_preset_get(0), &p);
    struct myo_error_list l = {0};
    CHECK(myo_problem_validate(&p, NULL, &l) == MYO_E_INVALID);
    CHECK(l.count == 1 && strcmp(l.items[0].pointer, "/horizon_s") == 0);
    CHECK(strstr(l.items[0].message, "required") != NULL);
    p.horizon_s = 20.0;
    CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_OK);
    /* paper eq. (14): w d sin(90 deg) */
    CHECK_CLOSE(myo_problem_demand_nm(&p), 118.78 * 0.279, 1e-12, 0);
}

static void test_presets(void)
{
    CHECK(myo_preset_count() == 1);
    CHECK(myo_preset_get(-1) == NULL);
    CHECK(myo_preset_get(1) == NULL);
    CHECK(myo_preset_find(NULL) == NULL);
    CHECK(myo_preset_find("nope") == NULL);
    CHECK(myo_preset_find("Elbow-Flexors") == NULL); /* case-sensitive */
    const struct myo_preset *e = myo_preset_find("elbow-flexors");
    CHECK(e != NULL && e == myo_preset_get(0));
    CHECK(e->n_muscles == 3);
    CHECK(strstr(e->source, "Garner & Pandy 2003") != NULL);
    CHECK(strstr(e->source, "Pigeon et al. 1996") != NULL);
    /* Garner & Pandy 2003 peak forces, Pigeon et al. 1996 moment arms at 90 deg */
    CHECK(strcmp(e->muscles[0].name, "BIC") == 0 && e->muscles[0].f0max_n == 849.29 &&
          e->muscles[0].moment_arm_m == 0.0483);
    CHECK(strcmp(e->muscles[1].name, "BRA") == 0 && e->muscles[1].f0max_n == 583.76 &&
          e->muscles[1].moment_arm_m == 0.0303);
    CHECK(strcmp(e->muscles[2].name, "BRD") == 0 && e->muscles[2].f0max_n == 101.56 &&
          e->muscles[2].moment_arm_m == 0.0687);
    for (int i = 0; i < 3; i++) {
        struct myo_muscle d;
        myo_muscle_default(&d);
        strcpy(d.name, e->muscles[i].name);
        d.f0max_n = e->muscles[i].f0max_n;
        d.moment_arm_m = e->muscles[i].moment_arm_m;
        d.arm = e->muscles[i].arm;
        CHECK(memcmp(&d, &e->muscles[i], sizeof d) == 0); /* everything else is Table 1 */
    }
    /* The arms against the angle: Pigeon et al. 1996's cubics, R = a0 + a1 t + a2 t^2 + a3 t^3
     * [mm, t in deg], re-expanded about 90 deg with Table 1's arm as the constant term. Their
     * value at 90 deg is Table 1's arm to the 0.1 mm it is given in (the check that the
     * coefficients are the ones Table 1 was read from), the preset's is Table 1's exactly, and
     * at every other angle the preset is Pigeon's cubic shifted by that rounding. */
    static const double pigeon[3][4] = {
        {14.660, 0.45322, 1.8047e-3, -2.9883e-5}, /* BIC */
        {5.5492, 0.23080, 2.3425e-3, -2.0530e-5}, /* BRA */
        {19.490, 0.16681, 10.084e-3, -6.5171e-5}, /* BRD */
    };
    for (int i = 0; i < 3; i++) {
        const struct myo_muscle *m = &e->muscles[i];
        const double *a = pigeon[i];
#define PIGEON_M(t) (1e-3 * (a[0] + (t) * (a[1] + (t) * (a[2] + (t)*a[3]))))
        double table1 = m->moment_arm_m, shift = table1 - PIGEON_M(90.0);
        CHECK(fabs(shift) < 0.05e-3);
        CHECK(m->arm.n_coef == 4 && !m->arm.radians && m->arm.origin == 90.0);
        CHECK(m->arm.range_lo == 0.0 && m->arm.range_hi == 150.0);
        CHECK(myo_muscle_moment_arm_m(m, 90.0) == table1);
        for (double t = 0.0; t <= 150.0; t += 7.5) {
            CHECK_CLOSE(myo_muscle_moment_arm_m(m, t), PIGEON_M(t) + shift, 1e-12, 0.0);
            CHECK(myo_muscle_moment_arm_m(m, t) > 0.005); /* a flexor over the whole range */
        }
#undef PIGEON_M
    }
    /* the biceps' arm peaks past 90 deg (near 94) and is about 30 % of it at full extension */
    CHECK(myo_muscle_moment_arm_m(&e->muscles[0], 94.0) >
          myo_muscle_moment_arm_m(&e->muscles[0], 90.0));
    CHECK(myo_muscle_moment_arm_m(&e->muscles[0], 0.0) < 0.35 * 0.0483);
    CHECK(e->load.weight_n == 118.78 && e->load.com_distance_m == 0.279);
    CHECK(e->load.inertia_kgm2 == 1.052 && e->load.elbow_angle_deg == 90.0);

    struct myo_problem p;
    myo_problem_default(&p);
    p.n_muscles = 5;
    p.load.weight_n = 1.0;
    myo_preset_apply(e, &p);
    CHECK(p.n_muscles == 3 && p.load.weight_n == 118.78);
    CHECK(p.muscles[3].name[0] == '\0' && p.muscles[4].f0max_n == 0.0);
}

static void test_strings(void)
{
    CHECK(strcmp(myo_objective_kind_str(MYO_OBJECTIVE_ACTIVATION), "activation") == 0);
    CHECK(strcmp(myo_objective_kind_str(MYO_OBJECTIVE_FATIGUE), "fatigue") == 0);
    CHECK(strcmp(myo_objective_kind_str(MYO_OBJECTIVE_STATIC), "static_activation") == 0);
    CHECK(strcmp(myo_method_str(MYO_METHOD_COLLOCATION), "collocation") == 0);
    CHECK(strcmp(myo_method_str(MYO_METHOD_FOURIER), "fourier") == 0);
    CHECK(strcmp(myo_initial_kind_str(MYO_INITIAL_HOLDING), "holding") == 0);
    CHECK(strcmp(myo_initial_kind_str(MYO_INITIAL_REST), "rest") == 0);
    CHECK(strcmp(myo_recruitment_order_str(MYO_RECRUIT_NORMAL), "normal") == 0);
    CHECK(strcmp(myo_recruitment_order_str(MYO_RECRUIT_REVERSE), "reverse") == 0);
    CHECK(strcmp(myo_method_str((enum myo_method)42), "unknown") == 0);
    CHECK(strcmp(myo_linear_solver_str(MYO_LINEAR_AUTO), "auto") == 0);
    CHECK(strcmp(myo_linear_solver_str(MYO_LINEAR_FRONTAL), "frontal") == 0);
    CHECK(strcmp(myo_linear_solver_str(MYO_LINEAR_MUMPS), "mumps") == 0);
}

static void test_muscle_rules(void)
{
    CASE("/muscles", MYO_E_INVALID, p->n_muscles = 0);
    CASE("/muscles", MYO_E_INVALID, p->n_muscles = -3);
    CASE("/muscles", MYO_E_LIMIT, lim->max_muscles = 2);
    CASE("/muscles/1/name", MYO_E_INVALID, p->muscles[1].name[0] = '\0');
    CASE("/muscles/1/name", MYO_E_INVALID, strcpy(p->muscles[1].name, "B A"));
    CASE("/muscles/1/name", MYO_E_INVALID, strcpy(p->muscles[1].name, "BR\xc3\xa9"));
    CASE("/muscles/2/name", MYO_E_INVALID, strcpy(p->muscles[2].name, "BIC"));
    CASE("/muscles/0/name", MYO_E_INVALID, memset(p->muscles[0].name, 'A', MYO_NAME_MAX));
    OK_CASE(strcpy(p->muscles[0].name, "a.b-c_D9"));
    OK_CASE(memset(p->muscles[0].name, 'A', MYO_NAME_MAX - 1));

    CASE("/muscles/2/f0max_n", MYO_E_INVALID, p->muscles[2].f0max_n = 0.0);
    CASE("/muscles/2/f0max_n", MYO_E_INVALID, p->muscles[2].f0max_n = -1.0);
    CASE("/muscles/2/f0max_n", MYO_E_INVALID, p->muscles[2].f0max_n = 100000.5);
    CASE("/muscles/2/f0max_n", MYO_E_INVALID, p->muscles[2].f0max_n = NAN);
    CASE("/muscles/2/f0max_n", MYO_E_INVALID, p->muscles[2].f0max_n = INFINITY);
    OK_CASE(p->muscles[2].f0max_n = 1e5);
    CASE("/muscles/0/moment_arm_m", MYO_E_INVALID, p->muscles[0].moment_arm_m = 0.0);
    CASE("/muscles/0/moment_arm_m", MYO_E_INVALID, p->muscles[0].moment_arm_m = -0.05);
    CASE("/muscles/0/moment_arm_m", MYO_E_INVALID, p->muscles[0].moment_arm_m = 1.01);
    CASE("/muscles/0/fibre_length_norm", MYO_E_INVALID, p->muscles[0].fibre_length = 0.39);
    CASE("/muscles/0/fibre_length_norm", MYO_E_INVALID, p->muscles[0].fibre_length = 1.61);
    OK_CASE(p->muscles[0].fibre_length = 0.4; p->muscles[1].fibre_length = 1.6);
    CASE("/muscles/0/fibre_velocity_norm", MYO_E_INVALID, p->muscles[0].fibre_velocity = -1.0);
    CASE("/muscles/0/fibre_velocity_norm", MYO_E_INVALID, p->muscles[0].fibre_velocity = 1.01);
    OK_CASE(p->muscles[0].fibre_velocity = 1.0; p->muscles[1].fibre_velocity = -0.99);
    /* a given initial state: one fraction of each kind per muscle, each in [0, 1], summing to
     * 1 within MYO_INITIAL_SUM_TOL, Ma within the stimulation limit; collocation only */
#define GIVEN                                                                                      \
    p->initial_state.kind = MYO_INITIAL_GIVEN;                                                     \
    p->initial_state.n_given = 3;                                                                  \
    for (int i_ = 0; i_ < 3; i_++) {                                                               \
        p->initial_state.ma[i_] = 0.1 * (i_ + 1);                                                  \
        p->initial_state.mf[i_] = 0.05 * i_;                                                       \
        p->initial_state.mr[i_] = 1.0 - p->initial_state.ma[i_] - p->initial_state.mf[i_];         \
    }
    OK_CASE(GIVEN);
    OK_CASE(GIVEN; p->initial_state.mr[1] += 0.9e-6);
    OK_CASE(GIVEN; p->initial_state.ma[0] = 0.0; p->initial_state.mr[0] = 1.0);
    CASE("/initial_state/Mr/1", MYO_E_INVALID, GIVEN; p->initial_state.mr[1] += 1.1e-6);
    CASE("/initial_state/Mr/2", MYO_E_INVALID, GIVEN; p->initial_state.mf[2] = 0.5);
    CASE("/initial_state/Mf/1", MYO_E_INVALID, GIVEN; p->initial_state.mf[1] = 1.2);
    CASE("/initial_state/Ma/0", MYO_E_INVALID, GIVEN; p->initial_state.ma[0] = -0.1);
    CASE("/initial_state/Mr/0", MYO_E_INVALID, GIVEN; p->initial_state.mr[0] = NAN);
    CASE("/initial_state/Ma", MYO_E_INVALID, GIVEN; p->initial_state.n_given = 2);
    CASE("/initial_state/Ma/2", MYO_E_INVALID, GIVEN; p->muscles[2].max_excitation = 0.25);
    CASE("/initial_state/ramp_s", MYO_E_INVALID, GIVEN; p->initial_state.ramp_s = 20.0);
    CASE("/initial_state/kind", MYO_E_UNSUPPORTED, GIVEN;
         p->discretization.method = MYO_METHOD_FOURIER);
    /* the longest hold: collocation, holding */
    OK_CASE(p->objective.kind = MYO_OBJECTIVE_ENDURANCE);
    CASE("/discretization/method", MYO_E_UNSUPPORTED, p->objective.kind = MYO_OBJECTIVE_ENDURANCE;
         p->discretization.method = MYO_METHOD_FOURIER);
    OK_CASE(p->objective.kind = MYO_OBJECTIVE_ENDURANCE; p->initial_state.kind = MYO_INITIAL_REST);
    OK_CASE(p->objective.kind = MYO_OBJECTIVE_ENDURANCE; GIVEN);
#undef GIVEN
    /* stimulation limits: a fraction of the full stimulus, 0 for a muscle not stimulated */
    CASE("/muscles/1/max_excitation", MYO_E_INVALID, p->muscles[1].max_excitation = 1.0001);
    CASE("/muscles/2/max_excitation", MYO_E_INVALID, p->muscles[2].max_excitation = -1e-9);
    CASE("/muscles/0/max_excitation", MYO_E_INVALID, p->muscles[0].max_excitation = NAN);
    OK_CASE(p->muscles[0].max_excitation = 0.0; p->muscles[1].max_excitation = 0.5);
    OK_CASE(p->muscles[2].max_excitation = 1.0);

    CASE("/muscles/0/fatigue/kf", MYO_E_INVALID, p->muscles[0].fatigue.kf = 0.0);
    CASE("/muscles/0/fatigue/kf", MYO_E_INVALID, p->muscles[0].fatigue.kf = 10.5);
    CASE("/muscles/1/fatigue/kr", MYO_E_INVALID, p->muscles[1].fatigue.kr = -1e-9);
    CASE("/muscles/1/fatigue/kr", MYO_E_INVALID, p->muscles[1].fatigue.kr = 11);
    OK_CASE(p->muscles[1].fatigue.kr = 0.0);
    CASE("/muscles/2/fatigue/ld", MYO_E_INVALID, p->muscles[2].fatigue.ld = 0.0);
    CASE("/muscles/2/fatigue/ld", MYO_E_INVALID, p->muscles[2].fatigue.ld = 1000.1);
    CASE("/muscles/2/fatigue/lr", MYO_E_INVALID, p->muscles[2].fatigue.lr = 0.0);
    CASE("/muscles/2/fatigue/lr", MYO_E_INVALID, p->muscles[2].fatigue.lr = NAN);
    OK_CASE(p->muscles[2].fatigue.lr = 30.0); /* Ld != Lr is fine with collocation */

    CASE("/muscles/1/recruitment/order", MYO_E_INVALID,
         p->muscles[1].recruitment.order = (enum myo_recruitment_order)7);
    CASE("/muscles/1/recruitment/a", MYO_E_INVALID, p->muscles[1].recruitment.a = 10.5);
    CASE("/muscles/1/recruitment/a", MYO_E_INVALID, p->muscles[1].recruitment.a = -10.5);
    CASE("/muscles/1/recruitment/b", MYO_E_INVALID, p->muscles[1].recruitment.b = -0.1);
    CASE("/muscles/1/recruitment/b", MYO_E_INVALID, p->muscles[1].recruitment.b = 10.1);
    /* 2a + b > 0: the activation must increase on [0, 1] */
    CASE("/muscles/1/recruitment/a", MYO_E_INVALID, p->muscles[1].recruitment.a = -0.3);
    CASE("/muscles/1/recruitment/a", MYO_E_INVALID, p->muscles[1].recruitment.a = -0.25);
    CASE("/muscles/1/recruitment/a", MYO_E_INVALID, p->muscles[1].recruitment.a = 0.0;
         p->muscles[1].recruitment.b = 0.0);
    OK_CASE(p->muscles[1].recruitment.a = -0.2);
    OK_CASE(p->muscles[1].recruitment.a = 0.0; p->muscles[1].recruitment.b = 1.0);
    OK_CASE(p->muscles[1].recruitment.a = 1.0; p->muscles[1].recruitment.b = 0.0);
    OK_CASE(p->muscles[1].recruitment.order = MYO_RECRUIT_REVERSE);
}

static void test_other_rules(void)
{
    CASE("/load/weight_n", MYO_E_INVALID, p->load.weight_n = 0.0);
    CASE("/load/weight_n", MYO_E_INVALID, p->load.weight_n = 2e5);
    /* a load the muscles cannot lift is the solver's answer, not a validation error */
    OK_CASE(p->load.weight_n = 1e5);
    CASE("/load/com_distance_m", MYO_E_INVALID, p->load.com_distance_m = 0.0);
    CASE("/load/com_distance_m", MYO_E_INVALID, p->load.com_distance_m = 2.5);
    CASE("/load/inertia_kgm2", MYO_E_INVALID, p->load.inertia_kgm2 = 0.0);
    CASE("/load/inertia_kgm2", MYO_E_INVALID, p->load.inertia_kgm2 = 101);
    CASE("/load/elbow_angle_deg", MYO_E_INVALID, p->load.elbow_angle_deg = 0.0);
    CASE("/load/elbow_angle_deg", MYO_E_INVALID, p->load.elbow_angle_deg = 180.0);
    CASE("/load/elbow_angle_deg", MYO_E_INVALID, p->load.elbow_angle_deg = -90.0);
    OK_CASE(p->load.elbow_angle_deg = 179.9);

    CASE("/objective/kind", MYO_E_INVALID, p->objective.kind = (enum myo_objective_kind)9);
    CASE("/objective/exponent", MYO_E_INVALID, p->objective.exponent = 1);
    CASE("/objective/exponent", MYO_E_INVALID, p->objective.exponent = 4);
    OK_CASE(p->objective.exponent = 2);
    CASE("/objective/regularization", MYO_E_INVALID, p->objective.regularization = -1e-9);
    CASE("/objective/regularization", MYO_E_INVALID, p->objective.regularization = 1.5);
    OK_CASE(p->objective.regularization = 0.0);

    CASE("/horizon_s", MYO_E_INVALID, p->horizon_s = 0.0);
    CASE("/horizon_s", MYO_E_INVALID, p->horizon_s = -5.0);
    CASE("/horizon_s", MYO_E_INVALID, p->horizon_s = NAN);
    CASE("/horizon_s", MYO_E_LIMIT, p->horizon_s = 3601.0);
    CASE("/horizon_s", MYO_E_LIMIT, lim->max_horizon_s = 10.0);
    OK_CASE(p->horizon_s = 3600.0);
    /* issue #18: what the solver cannot take is refused, whatever the configured limits */
    CASE("/horizon_s", MYO_E_INVALID, p->horizon_s = 4.9e-324);
    CASE("/horizon_s", MYO_E_INVALID, p->horizon_s = 0.999 * MYO_HORIZON_MIN_S);
    OK_CASE(p->horizon_s = MYO_HORIZON_MIN_S; p->discretization.intervals = 1000);
    CASE("/discretization/intervals", MYO_E_INVALID, p->horizon_s = 0.01;
         p->discretization.intervals = 10001);
    OK_CASE(p->horizon_s = 0.01; p->discretization.intervals = 10000);
    CASE("/discretization/omega0_rad_s", MYO_E_INVALID,
         p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.omega0_rad_s = 1e308);
    /* Nyquist on the grid: order x omega0 x horizon / intervals <= pi; 5, 20 s, 300 */
    CASE("/discretization/omega0_rad_s", MYO_E_INVALID,
         p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.omega0_rad_s = 1.01 * M_PI * 300 / (5 * 20.0));
    OK_CASE(p->discretization.method = MYO_METHOD_FOURIER;
            p->discretization.omega0_rad_s = 0.99 * M_PI * 300 / (5 * 20.0));
    CASE("/initial_state/ramp_s", MYO_E_INVALID, p->initial_state.kind = MYO_INITIAL_REST;
         p->initial_state.ramp_s = 1e-300);
    /* the result's size: samples x muscles (3 x 301 here) */
    CASE("/output/sample_interval_s", MYO_E_LIMIT, lim->max_output_values = 3 * 301 - 1);
    CASE("/output/sample_interval_s", MYO_E_LIMIT, p->horizon_s = 3600.0;
         p->output.sample_interval_s = 0.036);
    OK_CASE(p->horizon_s = 3600.0; p->output.sample_interval_s = 0.05);

    CASE("/discretization/intervals", MYO_E_INVALID, p->discretization.intervals = 1);
    CASE("/discretization/intervals", MYO_E_LIMIT, p->discretization.intervals = 20001);
    CASE("/discretization/intervals", MYO_E_LIMIT, lim->max_intervals = 100);
    CASE("/discretization/method", MYO_E_INVALID, p->discretization.method = (enum myo_method)3);
    OK_CASE(p->discretization.intervals = 2);
    OK_CASE(p->discretization.method = MYO_METHOD_FOURIER);
    CASE("/discretization/order", MYO_E_INVALID, p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.order = 0);
    CASE("/discretization/order", MYO_E_INVALID, p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.order = MYO_FOURIER_ORDER_MAX + 1);
    /* 2 n + 1 coefficients need as many grid intervals */
    CASE("/discretization/order", MYO_E_INVALID, p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.order = 5; p->discretization.intervals = 10);
    OK_CASE(p->discretization.method = MYO_METHOD_FOURIER; p->discretization.order = 5;
            p->discretization.intervals = 11);
    CASE("/discretization/omega0_rad_s", MYO_E_INVALID,
         p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.omega0_rad_s = -1.0);
    CASE("/discretization/omega0_rad_s", MYO_E_INVALID,
         p->discretization.method = MYO_METHOD_FOURIER;
         p->discretization.omega0_rad_s = INFINITY);
    OK_CASE(p->discretization.method = MYO_METHOD_FOURIER; p->discretization.omega0_rad_s = 0.3);

    CASE("/initial_state/kind", MYO_E_INVALID, p->initial_state.kind = (enum myo_initial_kind)3);
    CASE("/initial_state/ramp_s", MYO_E_INVALID, p->initial_state.kind = MYO_INITIAL_REST;
         p->initial_state.ramp_s = 0.0);
    CASE("/initial_state/ramp_s", MYO_E_INVALID, p->initial_state.kind = MYO_INITIAL_REST;
         p->initial_state.ramp_s = 20.0);
    OK_CASE(p->initial_state.kind = MYO_INITIAL_REST; p->initial_state.ramp_s = 19.9);
    OK_CASE(p->initial_state.ramp_s = -1.0); /* ignored when holding */

    CASE("/output/sample_interval_s", MYO_E_INVALID, p->output.sample_interval_s = -0.1);
    CASE("/output/sample_interval_s", MYO_E_INVALID, p->output.sample_interval_s = NAN);
    /* 20 s / 1e-5 s + 1 = 2000001 samples > 200001 */
    CASE("/output/sample_interval_s", MYO_E_LIMIT, p->output.sample_interval_s = 1e-5);
    /* exactly 200001, of one muscle (3 would be over the 250000 values of the result) */
    OK_CASE(p->n_muscles = 1; p->output.sample_interval_s = 1e-4);
    CASE("/output/sample_interval_s", MYO_E_LIMIT, lim->max_output_samples = 300);
    OK_CASE(p->output.sample_interval_s = 0.1);

    CASE("/solver/tolerance", MYO_E_INVALID, p->solver.tolerance = 1e-13);
    CASE("/solver/tolerance", MYO_E_INVALID, p->solver.tolerance = 0.1);
    OK_CASE(p->solver.tolerance = 1e-12);
    OK_CASE(p->solver.tolerance = 1e-2);
    CASE("/solver/max_iterations", MYO_E_INVALID, p->solver.max_iterations = 0);
    CASE("/solver/max_iterations", MYO_E_INVALID, p->solver.max_iterations = 100001);
    CASE("/solver/time_limit_s", MYO_E_INVALID, p->solver.time_limit_s = 0.0);
    CASE("/solver/time_limit_s", MYO_E_LIMIT, p->solver.time_limit_s = 601.0);
    CASE("/solver/time_limit_s", MYO_E_LIMIT, lim->max_time_limit_s = 30.0);
    CASE("/solver/moment_band", MYO_E_INVALID, p->solver.moment_band = 9e-5);
    CASE("/solver/moment_band", MYO_E_INVALID, p->solver.moment_band = 0.0021);
    CASE("/solver/moment_band", MYO_E_INVALID, p->solver.moment_band = NAN);
    OK_CASE(p->solver.moment_band = 1e-4);
    OK_CASE(p->solver.moment_band = 2e-3);
    CASE("/solver/linear_solver", MYO_E_INVALID,
         p->solver.linear_solver = (enum myo_linear_solver)7);
    OK_CASE(p->solver.linear_solver = MYO_LINEAR_FRONTAL);
    OK_CASE(p->solver.linear_solver = MYO_LINEAR_MUMPS);
}

static void test_combinations(void)
{
    CASE("/solver/linear_solver", MYO_E_UNSUPPORTED, p->solver.linear_solver = MYO_LINEAR_FRONTAL;
         p->discretization.method = MYO_METHOD_FOURIER);
    OK_CASE(p->solver.linear_solver = MYO_LINEAR_MUMPS;
            p->discretization.method = MYO_METHOD_FOURIER);
    CASE("/discretization/method", MYO_E_UNSUPPORTED, p->objective.kind = MYO_OBJECTIVE_STATIC;
         p->discretization.method = MYO_METHOD_FOURIER);
    OK_CASE(p->objective.kind = MYO_OBJECTIVE_STATIC);
    /* the Fourier transcription uses C = L (min(u, 1 - Mf) - Ma), exact only for Ld = Lr */
    CASE("/muscles/1/fatigue/lr", MYO_E_UNSUPPORTED, p->discretization.method = MYO_METHOD_FOURIER;
         p->muscles[1].fatigue.lr = 30.0);

    /* the first error decides the code; one error per bad field */
    struct myo_problem p;
    valid(&p);
    p.discretization.intervals = 50000; /* limit */
    p.muscles[0].f0max_n = -1;          /* invalid, but listed first */
    struct myo_error_list l = {0};
    CHECK(myo_problem_validate(&p, NULL, &l) == MYO_E_INVALID);
    CHECK(l.count == 2 && strcmp(l.items[0].pointer, "/muscles/0/f0max_n") == 0);
    CHECK(find(&l, "/discretization/intervals", MYO_E_LIMIT) == 1);
    CHECK(strstr(l.items[0].message, "-1") != NULL);
    CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_E_INVALID);

    /* too many muscles: the bounded arrays are never overrun, the list truncates */
    valid(&p);
    p.n_muscles = 1000;
    memset(&l, 0, sizeof l);
    CHECK(myo_problem_validate(&p, NULL, &l) == MYO_E_LIMIT);
    CHECK(strcmp(l.items[0].pointer, "/muscles") == 0);
    CHECK(l.count == MYO_ERROR_LIST_MAX && l.truncated);

    /* limits above the hard array size are clamped */
    struct myo_limits lim;
    myo_limits_default(&lim);
    lim.max_muscles = 1000;
    valid(&p);
    p.n_muscles = MYO_MUSCLES_MAX + 1;
    CHECK(myo_problem_validate(&p, &lim, NULL) == MYO_E_LIMIT);
}

/* muscles[].stimulation and output.stimulation_rate_hz (docs/model.md, stimulation
 * schedules): every rule, with its pointer. */
static void channel(struct myo_problem *p, int i, const char *name, double thr, double sat)
{
    struct myo_stimulation *st = &p->muscles[i].stimulation;
    st->enabled = true;
    snprintf(st->channel, sizeof st->channel, "%s", name);
    st->frequency_hz = 30.0;
    st->quantity = MYO_STIM_PULSE_WIDTH;
    st->threshold = thr;
    st->saturation = sat;
}

static void test_stimulation_rules(void)
{
    OK_CASE(channel(p, 0, "1", 80, 350); channel(p, 2, "ch-3", 0, 1000));
    OK_CASE(channel(p, 1, "2", 10, 200); p->muscles[1].stimulation.quantity = MYO_STIM_CURRENT);
    const char *sat = "/muscles/1/stimulation/pulse_width_us/saturation";
    const char *thr = "/muscles/1/stimulation/pulse_width_us/threshold";
    CASE(sat, MYO_E_INVALID, channel(p, 1, "2", 300, 200));
    CASE(sat, MYO_E_INVALID, channel(p, 1, "2", 300, 300));
    CASE(thr, MYO_E_INVALID, channel(p, 1, "2", -1, 300));
    CASE(thr, MYO_E_INVALID, channel(p, 1, "2", NAN, 300));
    CASE(sat, MYO_E_INVALID, channel(p, 1, "2", 100, INFINITY));
    CASE(sat, MYO_E_INVALID, channel(p, 1, "2", 100, 1000.5));
    CASE("/muscles/1/stimulation/current_ma/saturation", MYO_E_INVALID,
         channel(p, 1, "2", 10, 200.5);
         p->muscles[1].stimulation.quantity = MYO_STIM_CURRENT);
    CASE("/muscles/1/stimulation/current_ma/saturation", MYO_E_INVALID, channel(p, 1, "2", 10, 5);
         p->muscles[1].stimulation.quantity = MYO_STIM_CURRENT);
    CASE("/muscles/1/stimulation/frequency_hz", MYO_E_INVALID, channel(p, 1, "2", 10, 50);
         p->muscles[1].stimulation.frequency_hz = 0.0);
    CASE("/muscles/1/stimulation/frequency_hz", MYO_E_INVALID, channel(p, 1, "2", 10, 50);
         p->muscles[1].stimulation.frequency_hz = 201.0);
    CASE("/muscles/1/stimulation/frequency_hz", MYO_E_INVALID, channel(p, 1, "2", 10, 50);
         p->muscles[1].stimulation.frequency_hz = NAN);
    CASE("/muscles/1/stimulation/channel", MYO_E_INVALID, channel(p, 1, "", 10, 50));
    CASE("/muscles/1/stimulation/channel", MYO_E_INVALID, channel(p, 1, "a b", 10, 50));
    CASE("/muscles/2/stimulation/channel", MYO_E_INVALID, channel(p, 0, "7", 10, 50);
         channel(p, 2, "7", 10, 50));
    /* a channel on a muscle that is not stimulated is allowed: its schedule is all 0 */
    OK_CASE(channel(p, 2, "3", 10, 50); p->muscles[2].max_excitation = 0.0);

    CASE("/output/stimulation_rate_hz", MYO_E_INVALID, p->output.stimulation_rate_hz = 0.0);
    CASE("/output/stimulation_rate_hz", MYO_E_INVALID, p->output.stimulation_rate_hz = -5.0);
    CASE("/output/stimulation_rate_hz", MYO_E_INVALID, p->output.stimulation_rate_hz = 1000.5);
    CASE("/output/stimulation_rate_hz", MYO_E_INVALID, p->output.stimulation_rate_hz = NAN);
    OK_CASE(p->output.stimulation_rate_hz = 1000.0); /* no channel: no schedule to count */
    /* the output cap counts the updates: 301 samples x 3 muscles + 20001 updates x 2 channels
     * (20 s at 1000 Hz) = 40905 values */
    OK_CASE(channel(p, 0, "1", 10, 50); channel(p, 1, "2", 10, 50);
            p->output.stimulation_rate_hz = 1000.0);
    CASE("/output/stimulation_rate_hz", MYO_E_LIMIT, channel(p, 0, "1", 10, 50);
         channel(p, 1, "2", 10, 50); p->output.stimulation_rate_hz = 1000.0;
         lim->max_output_values = 40904);
    OK_CASE(channel(p, 0, "1", 10, 50); p->output.stimulation_rate_hz = 1000.0;
            p->horizon_s = 200.0; p->discretization.intervals = 2000);
    CASE("/output/stimulation_rate_hz", MYO_E_LIMIT, channel(p, 0, "1", 10, 50);
         p->output.stimulation_rate_hz = 1000.0; p->horizon_s = 200.0;
         lim->max_output_samples = 200000);
}

/* A moment arm as a polynomial in the elbow angle (docs/model.md, "Moment arms and posture"):
 * the closed form at given angles, the exact constant at the origin, the units, and every
 * rule of its validation with its pointer. */
#define POLY(i, unit_rad, ...)                                                                     \
    do {                                                                                           \
        const double c_[] = {__VA_ARGS__};                                                         \
        struct myo_moment_arm_fn *f_ = &p->muscles[i].arm;                                         \
        f_->n_coef = (int)(sizeof c_ / sizeof c_[0]);                                              \
        memcpy(f_->coef_m, c_, sizeof c_);                                                         \
        f_->radians = unit_rad;                                                                    \
        f_->origin = 0.0;                                                                          \
        f_->range_lo = 0.0;                                                                        \
        f_->range_hi = (unit_rad) ? M_PI : 180.0;                                                  \
    } while (0)

static void test_moment_arm_eval(void)
{
    struct myo_problem pb;
    struct myo_problem *p = &pb;
    valid(p);
    /* constant: the field itself, whatever the angle */
    CHECK(myo_muscle_moment_arm_m(&p->muscles[0], 37.0) == 0.0483);
    /* R(theta) = 0.02 + 3e-4 theta - 1.5e-6 theta^2 (deg): closed form at 30, 90 and 150 deg */
    POLY(0, false, 0.02, 3e-4, -1.5e-6);
    for (double th = 30.0; th <= 150.0; th += 60.0)
        CHECK_CLOSE(myo_muscle_moment_arm_m(&p->muscles[0], th),
                    0.02 + 3e-4 * th - 1.5e-6 * th * th, 1e-17, 1e-15);
    /* the same in radians: c_j scaled by (180/pi)^j gives the same arm */
    double k = 180.0 / M_PI;
    POLY(1, true, 0.02, 3e-4 * k, -1.5e-6 * k * k);
    CHECK_CLOSE(myo_muscle_moment_arm_m(&p->muscles[1], 75.0),
                myo_muscle_moment_arm_m(&p->muscles[0], 75.0), 0.0, 1e-14);
    /* centred on 90 deg: the arm there is c0 to the last bit, the paper's constant */
    POLY(2, false, 0.0687, 4.1e-4, -2.2e-6, 1e-9);
    p->muscles[2].arm.origin = 90.0;
    CHECK(myo_muscle_moment_arm_m(&p->muscles[2], 90.0) == 0.0687);
    CHECK_CLOSE(myo_muscle_moment_arm_m(&p->muscles[2], 120.0),
                0.0687 + 4.1e-4 * 30 - 2.2e-6 * 900 + 1e-9 * 27000, 1e-17, 1e-14);
    /* resolving sets moment_arm_m from the function at the load's angle, others untouched */
    p->load.elbow_angle_deg = 120.0;
    myo_problem_resolve_arms(p);
    CHECK(p->muscles[2].moment_arm_m == myo_muscle_moment_arm_m(&p->muscles[2], 120.0));
    valid(p);
    p->load.elbow_angle_deg = 120.0;
    myo_problem_resolve_arms(p);
    CHECK(p->muscles[0].moment_arm_m == 0.0483);
}

static void test_moment_arm_rules(void)
{
    /* validation: a function replaces the constant (its value is not checked then) */
    OK_CASE(POLY(0, false, 0.0483); p->muscles[0].moment_arm_m = -1.0);
    OK_CASE(POLY(0, true, 0.01963, -0.0144, 0.03031, 0.00887, -0.01418, 0.00285));
    OK_CASE(POLY(0, false, 1, 0, 0, 0, 0, 0, 0, 0); p->muscles[0].arm.coef_m[0] = 0.05);
    CASE("/muscles/0/moment_arm_m/coefficients_m", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.n_coef = MYO_ARM_COEF_MAX + 1);
    CASE("/muscles/0/moment_arm_m/coefficients_m", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.n_coef = -1);
    CASE("/muscles/0/moment_arm_m/coefficients_m/1", MYO_E_INVALID, POLY(0, false, 0.05, NAN));
    /* the arm at the request's angle must be a flexor's: (0, 1] m */
    CASE("/muscles/1/moment_arm_m", MYO_E_INVALID, POLY(1, false, 0.05, -1e-3)); /* -0.04 */
    CASE("/muscles/1/moment_arm_m", MYO_E_INVALID, POLY(1, false, 0.0));
    CASE("/muscles/1/moment_arm_m", MYO_E_INVALID, POLY(1, false, 0.5, 0.01)); /* 1.4 m */
    OK_CASE(POLY(1, false, 0.05, -1e-3); p->load.elbow_angle_deg = 45.0);      /* 0.005 */
    /* the angle must lie in the fit's range */
    CASE("/load/elbow_angle_deg", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.range_lo = 30.0; p->muscles[0].arm.range_hi = 80.0);
    CASE("/load/elbow_angle_deg", MYO_E_INVALID, POLY(0, true, 0.05);
         p->muscles[0].arm.range_hi = 1.5); /* 90 deg is 1.5708 rad */
    OK_CASE(POLY(0, true, 0.05); p->muscles[0].arm.range_hi = 1.571);
    CASE("/muscles/0/moment_arm_m/range", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.range_lo = 100.0; p->muscles[0].arm.range_hi = 100.0);
    CASE("/muscles/0/moment_arm_m/range/1", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.range_hi = 181.0);
    CASE("/muscles/0/moment_arm_m/range/1", MYO_E_INVALID, POLY(0, true, 0.05);
         p->muscles[0].arm.range_hi = 90.0); /* degrees given as radians */
    CASE("/muscles/0/moment_arm_m/range/0", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.range_lo = -1.0);
    CASE("/muscles/0/moment_arm_m/origin", MYO_E_INVALID, POLY(0, false, 0.05);
         p->muscles[0].arm.origin = INFINITY);
    CASE("/muscles/0/moment_arm_m/origin", MYO_E_INVALID, POLY(0, true, 0.05);
         p->muscles[0].arm.origin = 7.0);
}

int main(void)
{
    test_defaults();
    test_presets();
    test_strings();
    test_muscle_rules();
    test_other_rules();
    test_combinations();
    test_stimulation_rules();
    test_moment_arm_eval();
    test_moment_arm_rules();
    CHECK_DONE();
}
