/* src/transcribe/fourier.h — the paper's transcription: excitations as Fourier series (eq. 12).
 *
 * DESIGN: every excitation is u_i(t) = alpha0 + sum_{j=1..n} alpha_j sin(j w0 t) +
 * beta_j cos(j w0 t) (paper eq. 12, n = discretization.order), on a uniform grid of N
 * intervals. Validation guarantees Ld = Lr = L for this method; with the path constraint
 * u <= 1 - Mf the drive of eq. (7) is exactly C = L (u - Ma) (the min in
 * C = L (min(u, 1 - Mf) - Ma) is inactive), so eqs. (4) and (6) are linear in (Ma, Mf, u):
 * Ma' = L u - (L + kf) Ma, Mf' = kf Ma - kr Mf. They are discretized exactly for u linear
 * between the nodes (first-order hold, myo_foh_map); the series is smooth, so the hold's
 * error is O(h u'' / L) in the states: at order 5 and h = 67 ms the node states are within
 * 2e-5 (activation) and 6e-4 (fatigue, from rest) of the exact simulation; order 8 and more
 * with the fatigue objective (faster switching) exceed the verification's 1e-3 (measured).
 * The reported result is the exact re-simulation of the series itself (fourier_run.c), and
 * the difference is reported.
 *
 * Unknowns: the 2n + 1 coefficients of every muscle. The node states are linear in them, so
 * they are eliminated (condensed): (Ma_ik, Mf_ik) = S_ik v_i, S_ik the step map applied to the
 * basis, computed once. Kept as NLP variables with the dynamics as equality rows, every
 * coefficient column touches every row of its muscle, and MUMPS with the SCOTCH ordering that
 * nlp.c fixes spent 0.19 s per iteration at N = 300, order 5 (measured; 0.03 s with AMD);
 * condensed, the KKT matrix has n_muscles (2n + 1) dense columns and factors in
 * O(N n_muscles n^2) with any ordering (7-10 ms per iteration, still mostly MUMPS). The Newton
 * steps are the same up to Ipopt's regularization: the eliminated rows are linear, and Ipopt
 * keeps linear rows satisfied after its first full step.
 * The coefficients are represented in the basis orthonormalised on the grid (RMS 1 per
 * column): with w0 = pi / T the raw sines and cosines are far from orthogonal on [0, T]
 * (condition number 3.5e3 at order 5, growing ~5.6x per order), which would hand Ipopt an
 * ill-conditioned reduced Hessian; myo_fourier_coefficients() maps back to alpha, beta. Above
 * order ~9 the alpha, beta of some high harmonics are not numerically determined (their
 * columns are within rounding of the span of the others) and those are fixed at 0 (fourier.c,
 * MAX_AMPLIFICATION): order 50 keeps 53 of its 101 columns at 300 intervals.
 *
 * Initial state. Mf(0) = 0. Holding: Ma(0) = L u(0) / (L + kf), the equilibrium of eq. (4)
 * with the excitation the series starts with (the load is already held, so it is held in a
 * steady state). A free Ma(0), as in the collocation, lets the optimizer start with fibres
 * active that u(0) does not sustain: they relax within 1 / L = 17 ms, unseen by the nodes
 * (h = 67 ms), and the re-simulated moment dipped 13% below the demand in the first 50 ms
 * (measured, fatigue objective). Rest: Ma(0) = 0.
 *
 * Path rows at every node: 0 <= u_i(t_k) (eq. 13), u_i(t_k) + Mf_ik <= 1, Ma_ik + Mf_ik <= 1
 * (Ma, Mf >= 0 then follow: the step map's weights are positive).
 *
 * Eq. (14): a finite series cannot satisfy sum_i F_i R_i = w d sin(theta) at N + 1 nodes (301
 * equalities for 33 coefficients in the paper's case), so it is a band,
 * |sum_i F_i R_i - D(t_k)| <= band D at every node (D the full demand), plus one row: the
 * net angular impulse over the hold is zero, int (sum_i F_i R_i - D) dt = 0 (eq. 1 integrated:
 * the forearm ends the hold with the angular velocity it started with). Without that row the
 * optimizer keeps the moment at the lower edge of the band throughout, which biases both
 * objectives. Measured on the paper scenario (20 s), activation index, exact (collocation)
 * 8.391: band 1% 8.099 without the row, 8.347 with it; band 0.2% 8.333 without, 8.382 with.
 * The band is solver.moment_band (default 0.2%), the same tolerance the collocation keeps
 * between its nodes, so the two methods' indices are comparable; order 5
 * at 20 s meets even 0.05%, so 0.2% constrains the physics, not the series (the 1% first
 * planned only gave the optimizer room to under-produce the moment). From rest the demand ramps up
 * over ramp_s, which a series whose shortest period is 2 T / n cannot follow (infeasible even at a
 * 1% band, the least infeasibility 8.5%): the band and the impulse apply from the end of the ramp;
 * during it the moment is only kept below the full demand.
 *
 * Base frequency: w0 = pi / horizon unless the request gives one. With the periodic
 * w0 = 2 pi / T, u(T) = u(0), while fatigue forces the excitation to rise through the hold (Mf
 * grows, so Ma and u must grow to keep the moment): eq. (14) cannot hold at both ends (order 5,
 * 20 s: infeasible, the least infeasible point 10.6% off the demand). With pi / T the cosines
 * alone are a complete basis on [0, T] with no periodicity imposed.
 *
 * Objectives: sum_i int a_i^p dt (eq. 10) or sum_i int Mf_i^p dt (eq. 11) by Simpson's rule on
 * the nodes (its 3/8 variant on the last three intervals when N is odd). No regularization:
 * the coefficients determine u, so it is unique wherever the states are.
 * Derivatives: exact Jacobian; exact Hessian of the Lagrangian, sum_k S_ik^T H_ik S_ik per
 * muscle with H_ik the 2 x 2 Hessian of the objective and moment terms at node k (the muscles
 * do not couple). Built once (myo_fourier_new); the NLP callbacks never allocate. No I/O and
 * no Ipopt here: fourier_run.c drives the solve.
 */
#ifndef MYO_TRANSCRIBE_FOURIER_H
#define MYO_TRANSCRIBE_FOURIER_H

#include "model/trajectory.h"
#include "myoshare/result.h"
#include "myoshare/solve.h"
#include "nlp.h"

/** Exact step map of Ma' = L u - (L + kf) Ma, Mf' = kf Ma - kr Mf over a step h with u linear
 *  from u0 to u1 (first-order hold):
 *  Ma(h) = aa Ma + a0 u0 + a1 u1;  Mf(h) = fa Ma + ff Mf + f0 u0 + f1 u1. */
struct myo_foh_map {
    double aa, a0, a1, fa, ff, f0, f1;
};

/** The map for rates p (L = p->ld) and step h > 0. Any kr >= 0, including kr = 0 and
 *  kr = L + kf (a double eigenvalue). */
void myo_foh_map_compute(const struct myo_fatigue_params *p, double h, struct myo_foh_map *map);

/** Base frequency of the series for a problem: omega0_rad_s, or pi / horizon_s when 0. */
double myo_fourier_omega0(const struct myo_problem *problem);

/** The basis of eq. (12) at t: phi[0] = 1, phi[2j - 1] = sin(j w0 t), phi[2j] = cos(j w0 t). */
void myo_fourier_basis(int order, double omega0, double t, double *phi);

struct myo_fourier;

/** Builds the transcription of a validated Fourier problem on a uniform grid of
 *  discretization.intervals intervals, with the eq. (14) band relative to the full demand and,
 *  when impulse is true, the zero-net-impulse row. problem is borrowed and must outlive the
 *  transcription. */
enum myo_status myo_fourier_new(const struct myo_problem *problem, double band, bool impulse,
                                struct myo_fourier **out, struct myo_error *err);
void myo_fourier_free(struct myo_fourier *fourier);

const struct myo_nlp *myo_fourier_nlp(const struct myo_fourier *fourier);

/** The transcription's node states for x: ma[k n + i], mf[k n + i], (N + 1) n values each. */
void myo_fourier_node_states(const struct myo_fourier *fourier, const double *x, double *ma,
                             double *mf);

/** The paper's coefficients of eq. (12) for x: coef[i q + j], q = 2 order + 1, in the order of
 *  myo_fourier_basis() (alpha0, alpha_1, beta_1, ...). */
void myo_fourier_coefficients(const struct myo_fourier *fourier, const double *x, double *coef);

/** The inverse: writes the basis weights of x that give the coefficients coef. */
void myo_fourier_set_coefficients(const struct myo_fourier *fourier, const double *coef, double *x);

/** Initial point: the least-squares fit (at the nodes) of the excitation of guess, a
 *  trajectory on the same grid (the static strategy). */
void myo_fourier_initial_guess(const struct myo_fourier *fourier, const struct myo_traj *guess,
                               double *x);

#endif
