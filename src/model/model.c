/* src/model/model.c — the physiological model (see model.h). */
#include "model.h"

#include <math.h>
#include <stddef.h>

double myo_model_activation(const struct myo_recruitment *r, double ma, double *da, double *d2a)
{
    double a, d1, d2;
    if (r->order == MYO_RECRUIT_REVERSE) {
        /* paper Fig. 2b: reverse (FES) order, the point mirror of eq. (3) about (1/2, (A+B)/2) */
        a = (2.0 * r->a + r->b) * ma - r->a * ma * ma;
        d1 = 2.0 * r->a + r->b - 2.0 * r->a * ma;
        d2 = -2.0 * r->a;
    } else {
        /* paper eq. (3): a = A Ma^2 + B Ma */
        a = r->a * ma * ma + r->b * ma;
        d1 = 2.0 * r->a * ma + r->b;
        d2 = 2.0 * r->a;
    }
    if (da != NULL)
        *da = d1;
    if (d2a != NULL)
        *d2a = d2;
    return a;
}

double myo_model_activation_inverse(const struct myo_recruitment *r, double a)
{
    /* Solve q(Ma) = a for the root in [0, 1]; q is monotone there (validated). Written as
     * 2c / (-b - sqrt(b^2 - 4qc)) forms to stay accurate when the quadratic term vanishes. */
    double qa, qb;
    if (r->order == MYO_RECRUIT_REVERSE) {
        qa = -r->a;
        qb = 2.0 * r->a + r->b;
    } else {
        qa = r->a;
        qb = r->b;
    }
    if (a <= 0.0)
        return 0.0;
    double disc = qb * qb + 4.0 * qa * a;
    if (disc < 0.0)
        disc = 0.0;
    double ma = 2.0 * a / (qb + sqrt(disc));
    if (!(ma >= 0.0))
        ma = 0.0;
    if (ma > 1.0)
        ma = 1.0;
    return ma;
}

int myo_model_drive_regime(double u, double ma, double mr)
{
    if (u < ma)
        return 0;
    if (u < ma + mr)
        return 1;
    return 2;
}

double myo_model_drive(const struct myo_fatigue_params *p, double u, double ma, double mr)
{
    switch (myo_model_drive_regime(u, ma, mr)) {
    case 0:
        return p->lr * (u - ma); /* paper eq. (7), first case: relax toward the demand */
    case 1:
        return p->ld * (u - ma); /* eq. (7), second case: recruit toward the demand */
    default:
        return p->ld * mr; /* eq. (7), third case: not enough rested fibres, recruit all */
    }
}

void myo_model_fatigue_rhs(const struct myo_fatigue_params *p, double u, double ma, double mr,
                           double mf, double d[3])
{
    double c = myo_model_drive(p, u, ma, mr);
    d[0] = c - p->kf * ma;          /* paper eq. (4) */
    d[1] = -c + p->kr * mf;         /* paper eq. (5) */
    d[2] = p->kf * ma - p->kr * mf; /* paper eq. (6) */
}

double myo_model_force_length(double fibre_length)
{
    /* Thelen 2003, eq. (3): active force-length, gamma = 0.45 */
    double x = fibre_length - 1.0;
    return exp(-x * x / 0.45);
}

double myo_model_force_velocity(double v)
{
    /* Thelen 2003, eq. (6) inverted to fv(v) with Af = 0.25 and Flen = 1.4 (the maximum
     * normalised lengthening force); v in units of Vmax, negative when shortening. */
    const double af = 0.25, flen = 1.4;
    if (v <= -1.0)
        return 0.0;
    if (v <= 0.0)
        return (1.0 + v) / (1.0 - v / af);
    /* lengthening, Thelen's b = (2 + 2/Af)(Flen - F)/(Flen - 1) solved for F: rises from 1
     * at v = 0 toward Flen */
    const double k = 2.0 * (1.0 + 1.0 / af) / (flen - 1.0);
    return (1.0 + v * k * flen) / (1.0 + v * k);
}

double myo_model_moment_gain(const struct myo_muscle *m)
{
    return m->f0max_n * m->moment_arm_m * myo_model_force_length(m->fibre_length) *
           myo_model_force_velocity(m->fibre_velocity);
}

double myo_model_force(const struct myo_muscle *m, double ma, double mf)
{
    /* paper eq. (2) F = a fl fv Fmax with eq. (8) Fmax = F0max (1 - Mf) */
    double a = myo_model_activation(&m->recruitment, ma, NULL, NULL);
    return a * myo_model_force_length(m->fibre_length) *
           myo_model_force_velocity(m->fibre_velocity) * m->f0max_n * (1.0 - mf);
}

double myo_model_demand_nm(const struct myo_load *load)
{
    /* paper eq. (14): the static hold needs sum F R = w d sin(theta) */
    return load->weight_n * load->com_distance_m * sin(load->elbow_angle_deg * M_PI / 180.0);
}

double myo_model_angular_acceleration(const struct myo_load *load, double muscle_moment_nm)
{
    /* paper eq. (1) */
    return (muscle_moment_nm - myo_model_demand_nm(load)) / load->inertia_kgm2;
}

double myo_model_ipow(double x, int p)
{
    double r = 1.0;
    for (int j = 0; j < p; j++)
        r *= x;
    return r;
}

double myo_model_integrand(enum myo_objective_kind kind, int p, const struct myo_recruitment *r,
                           double ma, double mf, double d[2], double dd[3])
{
    if (kind == MYO_OBJECTIVE_FATIGUE) {
        /* paper eq. (11): Mf^p */
        d[0] = 0.0;
        d[1] = p * myo_model_ipow(mf, p - 1);
        dd[0] = dd[1] = 0.0;
        dd[2] = p * (p - 1) * myo_model_ipow(mf, p - 2);
        return myo_model_ipow(mf, p);
    }
    /* paper eq. (10): a(Ma)^p */
    double a1, a2, a = myo_model_activation(r, ma, &a1, &a2);
    d[0] = p * myo_model_ipow(a, p - 1) * a1;
    d[1] = 0.0;
    dd[0] = p * (p - 1) * myo_model_ipow(a, p - 2) * a1 * a1 + p * myo_model_ipow(a, p - 1) * a2;
    dd[1] = dd[2] = 0.0;
    return myo_model_ipow(a, p);
}

double myo_model_moment_term(const struct myo_recruitment *r, double gain, double ma, double mf,
                             double d[2], double dd[3])
{
    double a1, a2, a = myo_model_activation(r, ma, &a1, &a2);
    d[0] = gain * a1 * (1.0 - mf);
    d[1] = -gain * a;
    dd[0] = gain * a2 * (1.0 - mf);
    dd[1] = -gain * a1;
    dd[2] = 0.0;
    return gain * a * (1.0 - mf);
}
