/* tests/unit/test_model.c — the physiological model against closed forms and finite differences. */
#include "check.h"
#include "model/model.h"
#include "myoshare/result.h"

#include <string.h>

static void test_activation(void)
{
    struct myo_recruitment n = {MYO_RECRUIT_NORMAL, 0.5, 0.5};
    struct myo_recruitment r = {MYO_RECRUIT_REVERSE, 0.5, 0.5};
    /* both curves pass through (0,0) and (1,1) (paper Fig. 2) */
    CHECK_CLOSE(myo_model_activation(&n, 0.0, NULL, NULL), 0.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_activation(&n, 1.0, NULL, NULL), 1.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_activation(&r, 0.0, NULL, NULL), 0.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_activation(&r, 1.0, NULL, NULL), 1.0, 1e-15, 0);
    /* normal is convex and below the diagonal, reverse concave and above */
    CHECK(myo_model_activation(&n, 0.5, NULL, NULL) < 0.5);
    CHECK(myo_model_activation(&r, 0.5, NULL, NULL) > 0.5);
    CHECK_CLOSE(myo_model_activation(&n, 0.5, NULL, NULL), 0.375, 1e-15, 0);
    CHECK_CLOSE(myo_model_activation(&r, 0.5, NULL, NULL), 0.625, 1e-15, 0);
    /* derivatives against central differences, inverse round trip */
    const struct myo_recruitment *rs[2] = {&n, &r};
    for (int k = 0; k < 2; k++) {
        for (double ma = 0.05; ma < 1.0; ma += 0.1) {
            double da, d2a, h = 1e-6;
            myo_model_activation(rs[k], ma, &da, &d2a);
            double fp = myo_model_activation(rs[k], ma + h, NULL, NULL);
            double fm = myo_model_activation(rs[k], ma - h, NULL, NULL);
            double dp, dm;
            myo_model_activation(rs[k], ma + h, &dp, NULL);
            myo_model_activation(rs[k], ma - h, &dm, NULL);
            CHECK_CLOSE(da, (fp - fm) / (2 * h), 1e-8, 0);
            CHECK_CLOSE(d2a, (dp - dm) / (2 * h), 1e-7, 0);
            double a = myo_model_activation(rs[k], ma, NULL, NULL);
            CHECK_CLOSE(myo_model_activation_inverse(rs[k], a), ma, 1e-12, 0);
        }
    }
    struct myo_recruitment lin = {MYO_RECRUIT_NORMAL, 0.0, 1.0};
    CHECK_CLOSE(myo_model_activation_inverse(&lin, 0.3), 0.3, 1e-15, 0);
}

static void test_drive(void)
{
    struct myo_fatigue_params p = {0.016, 0.0024, 60.0, 30.0};
    /* paper eq. (7), the three cases */
    CHECK_CLOSE(myo_model_drive(&p, 0.2, 0.5, 0.3), 30.0 * (0.2 - 0.5), 1e-12, 0);
    CHECK_CLOSE(myo_model_drive(&p, 0.6, 0.5, 0.3), 60.0 * (0.6 - 0.5), 1e-12, 0);
    CHECK_CLOSE(myo_model_drive(&p, 0.9, 0.5, 0.3), 60.0 * 0.3, 1e-12, 0);
    CHECK(myo_model_drive_regime(0.2, 0.5, 0.3) == 0);
    CHECK(myo_model_drive_regime(0.5, 0.5, 0.3) == 1);
    CHECK(myo_model_drive_regime(0.8, 0.5, 0.3) == 2);
    /* continuous across the regime boundaries */
    CHECK_CLOSE(myo_model_drive(&p, 0.5 - 1e-12, 0.5, 0.3), myo_model_drive(&p, 0.5, 0.5, 0.3),
                1e-9, 0);
    CHECK_CLOSE(myo_model_drive(&p, 0.8 - 1e-12, 0.5, 0.3), myo_model_drive(&p, 0.8, 0.5, 0.3),
                1e-9, 0);
    /* the fibre pool is conserved: dMa + dMr + dMf = 0 */
    double d[3];
    for (double u = 0.0; u <= 1.0; u += 0.05) {
        myo_model_fatigue_rhs(&p, u, 0.4, 0.35, 0.25, d);
        CHECK_CLOSE(d[0] + d[1] + d[2], 0.0, 1e-12, 0);
    }
}

static void test_hill_and_limb(void)
{
    CHECK_CLOSE(myo_model_force_length(1.0), 1.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_force_length(1.5), exp(-0.25 / 0.45), 1e-15, 0);
    CHECK_CLOSE(myo_model_force_velocity(0.0), 1.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_force_velocity(-1.0), 0.0, 1e-15, 0);
    CHECK_CLOSE(myo_model_force_velocity(1e-9), 1.0, 1e-6, 0);
    CHECK_CLOSE(myo_model_force_velocity(-1e-9), 1.0, 1e-6, 0);
    CHECK(myo_model_force_velocity(1.0) > 1.0 && myo_model_force_velocity(1.0) < 1.4);
    CHECK(myo_model_force_velocity(-0.5) > 0.0 && myo_model_force_velocity(-0.5) < 1.0);
    /* monotone increasing over [-1, 2] */
    for (double v = -1.0; v < 2.0; v += 0.01)
        CHECK(myo_model_force_velocity(v + 0.01) > myo_model_force_velocity(v));

    struct myo_muscle m = {.f0max_n = 849.29,
                           .moment_arm_m = 0.0483,
                           .fibre_length = 1.0,
                           .fibre_velocity = 0.0,
                           .recruitment = {MYO_RECRUIT_NORMAL, 0.5, 0.5}};
    /* eq. (2), (8): F = a fl fv F0max (1 - Mf) */
    CHECK_CLOSE(myo_model_force(&m, 1.0, 0.0), 849.29, 1e-12, 0);
    CHECK_CLOSE(myo_model_force(&m, 0.5, 0.2), 0.375 * 849.29 * 0.8, 1e-12, 0);
    CHECK_CLOSE(myo_model_moment_gain(&m), 849.29 * 0.0483, 1e-12, 0);

    struct myo_load load = {118.78, 0.279, 1.052, 90.0};
    CHECK_CLOSE(myo_model_demand_nm(&load), 118.78 * 0.279, 1e-12, 0);
    load.elbow_angle_deg = 30.0;
    CHECK_CLOSE(myo_model_demand_nm(&load), 118.78 * 0.279 * 0.5, 1e-12, 0);
    CHECK_CLOSE(myo_model_angular_acceleration(&load, 118.78 * 0.279 * 0.5 + 1.052), 1.0, 1e-12, 0);
}

/* The schedule of a channel against its closed form: u(t) = t / T (muscle 0) and
 * u(t) = 1 - t / T (muscle 1), T = 1.03 s, at 20 Hz: updates j / 20 for j = 0 .. 20, value
 * 0 where u <= 1e-6, else threshold + u (saturation - threshold). */
static void ramps(void *ctx, double t, double *u)
{
    double T = *(const double *)ctx;
    u[0] = t / T;
    u[1] = 1.0 - t / T;
    u[2] = 0.5;
}

static void test_stimulation_schedule(void)
{
    struct myo_stimulation pw = {true, "1", true, 30.0, MYO_STIM_PULSE_WIDTH, 80.0, 350.0};
    CHECK(myo_stimulation_value(&pw, 0.0) == 0.0);
    CHECK(myo_stimulation_value(&pw, 1e-6) == 0.0); /* at the off threshold: no pulse */
    CHECK(myo_stimulation_value(&pw, -0.5) == 0.0);
    CHECK(myo_stimulation_value(&pw, NAN) == 0.0);
    CHECK_CLOSE(myo_stimulation_value(&pw, 2e-6), 80.0 + 2e-6 * 270.0, 1e-12, 0);
    CHECK_CLOSE(myo_stimulation_value(&pw, 0.5), 215.0, 1e-12, 0);
    CHECK_CLOSE(myo_stimulation_value(&pw, 1.0), 350.0, 1e-12, 0);
    CHECK_CLOSE(myo_stimulation_value(&pw, 1.5), 350.0, 1e-12, 0);

    CHECK(myo_stimulation_times(20.0, 1.03, NULL) == 21);
    CHECK(myo_stimulation_times(20.0, 1.0, NULL) == 21); /* the end itself is an update */
    CHECK(myo_stimulation_times(50.0, 0.0, NULL) == 1);
    CHECK(myo_stimulation_times(0.0, 1.0, NULL) == 0);

    struct myo_problem p;
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &p);
    p.muscles[0].stimulation = pw;
    p.muscles[1].stimulation =
        (struct myo_stimulation){true, "biceps-2", false, 25.0, MYO_STIM_CURRENT, 12.0, 45.0};
    p.output.stimulation_rate_hz = 20.0;
    struct myo_result r;
    myo_result_init(&r);
    r.n_muscles = 3;
    double T = 1.03;
    CHECK(myo_result_fill_stimulation(&p, T, ramps, &T, &r, NULL) == MYO_OK);
    const struct myo_stimulation_set *set = &r.stimulation;
    CHECK(set->n_samples == 21 && set->n_channels == 2 && set->rate_hz == 20.0);
    CHECK(set->channels[0].muscle == 0 && set->channels[1].muscle == 1);
    CHECK(strcmp(set->channels[1].channel, "biceps-2") == 0 && !set->channels[1].channel_is_number);
    CHECK(set->channels[1].quantity == MYO_STIM_CURRENT && set->channels[1].frequency_hz == 25.0);
    for (int j = 0; j < set->n_samples; j++) {
        double t = j / 20.0, u0 = t / T, u1 = 1.0 - t / T;
        CHECK_CLOSE(set->time_s[j], t, 1e-15, 0);
        CHECK_CLOSE(set->channels[0].excitation[j], u0, 1e-15, 0);
        CHECK_CLOSE(set->channels[0].value[j], j == 0 ? 0.0 : 80.0 + u0 * 270.0, 1e-12, 1e-15);
        CHECK_CLOSE(set->channels[1].value[j], 12.0 + u1 * 33.0, 1e-12, 1e-15);
    }
    myo_result_deinit(&r);
    CHECK(r.stimulation.time_s == NULL && r.stimulation.n_channels == 0);

    /* no channel: nothing allocated */
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &p);
    myo_result_init(&r);
    CHECK(myo_result_fill_stimulation(&p, T, ramps, &T, &r, NULL) == MYO_OK);
    CHECK(r.stimulation.n_channels == 0 && r.stimulation.time_s == NULL);
    myo_result_deinit(&r);
}

int main(void)
{
    test_activation();
    test_drive();
    test_hill_and_limb();
    test_stimulation_schedule();
    CHECK_DONE();
}
