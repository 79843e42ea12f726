/* src/model/model.h — the physiological model: fatigue dynamics, recruitment, Hill force, limb.
 *
 * Pure functions of their arguments: no state, no I/O, no allocation. Every formula names its
 * source beside it; docs/model.md lists them all.
 */
#ifndef MYO_MODEL_MODEL_H
#define MYO_MODEL_MODEL_H

#include "myoshare/problem.h"

/** Activation a(Ma) with its first and second derivatives (da, d2a may be NULL).
 *  Normal order, paper eq. (3): a = A Ma^2 + B Ma.
 *  Reverse (FES) order, paper Fig. 2b: the point mirror a = (2A + B) Ma - A Ma^2. */
double myo_model_activation(const struct myo_recruitment *r, double ma, double *da, double *d2a);

/** Inverse of the activation on [0, 1]: the Ma that gives activation a (clamped to [0, 1]). */
double myo_model_activation_inverse(const struct myo_recruitment *r, double a);

/** The exact piecewise drive C of paper eq. (7) (Xia & Frey-Law 2008), 1/s. */
double myo_model_drive(const struct myo_fatigue_params *p, double u, double ma, double mr);

/** Which branch of eq. (7) applies: 0 relax (u < Ma), 1 recruit (Ma <= u < Ma + Mr),
 *  2 saturated (u >= Ma + Mr). */
int myo_model_drive_regime(double u, double ma, double mr);

/** Right-hand side of paper eqs. (4)-(6): d[0] = dMa/dt, d[1] = dMr/dt, d[2] = dMf/dt. */
void myo_model_fatigue_rhs(const struct myo_fatigue_params *p, double u, double ma, double mr,
                           double mf, double d[3]);

/** Thelen 2003 active force-length curve: exp(-(l - 1)^2 / gamma), gamma = 0.45. */
double myo_model_force_length(double fibre_length);

/** Thelen 2003 force-velocity curve in normalised velocity v = V / Vmax (v < 0 shortening),
 *  Af = 0.25, Flen = 1.4; fv(0) = 1. */
double myo_model_force_velocity(double fibre_velocity);

/** Constant moment gain of a muscle in an isometric hold: F0max R fl fv, N m. */
double myo_model_moment_gain(const struct myo_muscle *m);

/** Muscle force of paper eqs. (2) and (8): a(Ma) fl fv F0max (1 - Mf), N. */
double myo_model_force(const struct myo_muscle *m, double ma, double mf);

/** Demanded moment of paper eq. (14): w d sin(theta), N m. */
double myo_model_demand_nm(const struct myo_load *load);

/** x^p for a small integer p >= 0 (the objective exponents), exact in the multiplications. */
double myo_model_ipow(double x, int p);

/** Integrand of the dynamic objectives at one state, with its derivatives in (Ma, Mf):
 *  fatigue Mf^p (paper eq. 11), otherwise a(Ma)^p (eq. 10). d = (d/dMa, d/dMf),
 *  dd = (d2/dMa2, d2/dMf dMa, d2/dMf2). */
double myo_model_integrand(enum myo_objective_kind kind, int p, const struct myo_recruitment *r,
                           double ma, double mf, double d[2], double dd[3]);

/** A muscle's moment term gain a(Ma) (1 - Mf) of eqs. (2), (8), (14), with its derivatives in
 *  (Ma, Mf) laid out as for myo_model_integrand(). */
double myo_model_moment_term(const struct myo_recruitment *r, double gain, double ma, double mf,
                             double d[2], double dd[3]);

/** Angular acceleration of paper eq. (1) for a net muscle moment, rad/s^2. */
double myo_model_angular_acceleration(const struct myo_load *load, double muscle_moment_nm);

#endif
