/* src/verify/simulate.h — verification integrator: re-simulates excitations with the exact model.
 *
 * DESIGN: myo_simulate() integrates, for every muscle, the three fibre fractions (Ma, Mr, Mf) of
 * paper eqs. (4)-(6) under the exact piecewise drive C of eq. (7) (Xia & Frey-Law 2008), for a
 * caller-supplied excitation u(t) that is smooth inside each segment [breaks[k], breaks[k+1]]
 * and may jump at the breaks. It is independent of every transcription so that an optimizer's
 * result can be checked against it. All three fractions are integrated (Mr is not eliminated),
 * so Ma + Mr + Mf = 1 is an independent check, reported as max_partition_error.
 * Method: Dormand-Prince 5(4) with FSAL, the PI step-size controller and the order-4 dense
 * output of Hairer's DOPRI5, and a fresh initial step (HINIT) at every segment start. No step
 * crosses a break; every call of u is made with the index of the segment the time lies in.
 * Switches: inside a step each muscle's branch of eq. (7) is frozen, so every Runge-Kutta step
 * sees a smooth right-hand side. After a step is accepted the switching functions of the frozen
 * branch (g1 = u - Ma, g2 = u - Ma - Mr) are sampled on the dense output at the stage abscissae
 * and one more point; when one has passed to the wrong side, the earliest root of g = 0 is
 * located by the Illinois method to ~1e-13 (relative in t, absolute below 1 s), the step is
 * recomputed from its start up to the root (so the state there is the 5th-order one and no step
 * straddles a kink), and the integration restarts there in the new branch.
 * Chattering guard (hysteresis): a switch is declared only once g is past the surface by more
 * than event_band local error tolerances, atol + rtol max(|u|, Ma + Mr); the switch itself is
 * still placed at g = 0. The state, hence g, is only known to about that tolerance: a fixed band
 * of 1e-12 was tried and, at rtol 1e-9, let the integration noise of a trajectory sliding along
 * g1 = 0 flip the branch at almost every step (18,000 switches and 9,000 rejections in 300 s).
 * C is continuous and the branches either side of a surface differ by L |g| (L = Ld, or
 * |Ld - Lr|), so keeping a branch inside the band changes the drive by at most L * band and the
 * state by about the band. Crossings that go out and back between two samples of one step are
 * missed (the step then straddles the kink, with the same bound).
 * Called by the verification of solve results and by tests; it allocates one workspace per call
 * (malloc) and frees it before returning; no I/O, no globals except const tables, no threads.
 *
 * Ownership: every pointer argument is borrowed for the call only; nothing is kept after it
 * returns. out_x, stats and err are caller storage filled by the call. On an error return the
 * rows of out_x for outputs already passed may have been written and the rest are untouched;
 * stats is filled (with what was done up to the failure) whatever the return.
 */
#ifndef MYO_VERIFY_SIMULATE_H
#define MYO_VERIFY_SIMULATE_H

#include "myoshare/problem.h"
#include "myoshare/status.h"

/** Fills u[0..n-1] at time t of segment `segment` (t in [breaks[segment], breaks[segment+1]],
 *  both ends included). u must be smooth in t inside a segment; it may jump at the breaks.
 *  Returns 0 on success; any other value stops the simulation (MYO_E_INVALID). Values outside
 *  [0, 1] are integrated as given; a non-finite value is MYO_E_NUMERIC. */
typedef int (*myo_sim_excitation_fn)(int segment, double t, double *u, void *user);

struct myo_sim_settings {
    double rtol;    /**< relative tolerance of the local error, default 1e-9, in [1e-14, 1) */
    double atol;    /**< absolute tolerance, default 1e-11, > 0 */
    double h_max;   /**< largest step, s; default 0 = no limit besides the segments */
    long max_steps; /**< attempted steps (accepted + rejected) before MYO_E_NUMERIC, 1e7 */
    /** hysteresis of the switch detection (see DESIGN), in local error tolerances
     *  atol + rtol max(|u|, Ma + Mr); default 4, in [0, 1000], 0 disables the guard */
    double event_band;
};

/** One located switch of eq. (7)'s branch: 0 relax, 1 recruit, 2 saturated
 *  (as myo_model_drive_regime()). */
struct myo_sim_switch {
    double t;
    int muscle;
    int from;
    int to;
};

#define MYO_SIM_SWITCH_LOG_MAX 64

struct myo_sim_stats {
    long steps;           /**< accepted steps (a step cut at a switch counts once) */
    long rejected;        /**< steps rejected by the error test */
    long rhs_evals;       /**< right-hand side evaluations */
    long u_evals;         /**< all calls of u, including event sampling and root finding */
    long regime_switches; /**< switches located on the dense output (branch changes caused by
                               a jump of u at a break are not counted) */
    /** max |Ma + Mr + Mf - 1| over every accepted step end and every output */
    double max_partition_error;
    int switches_logged; /**< min(regime_switches, MYO_SIM_SWITCH_LOG_MAX) */
    struct myo_sim_switch switches[MYO_SIM_SWITCH_LOG_MAX]; /**< the first ones, in time order */
};

/** Fills the defaults documented on each field. */
void myo_sim_settings_default(struct myo_sim_settings *settings);

/** MYO_OK, or MYO_E_INVALID with a message naming the field. */
enum myo_status myo_sim_settings_validate(const struct myo_sim_settings *settings,
                                          struct myo_error *err);

/** Simulates n muscles over [breaks[0], breaks[n_segments]] from x0 and samples the state at
 *  out_t.
 *  n in [1, 2^24]; muscles[i].fatigue gives kf, kr, ld, lr (nothing else is read). breaks:
 * n_segments + 1 strictly increasing finite times. x0: 3n values (Ma, Mr, Mf) per muscle, each in
 *  [-1e-6, 1 + 1e-6] with a sum within 1e-6 of 1. out_t: n_out non-decreasing times inside
 *  [breaks[0], breaks[n_segments]] (may be NULL when n_out = 0). out_x: n_out * 3n values, row j
 *  holding (Ma, Mr, Mf) of every muscle at out_t[j]. settings NULL means the defaults; stats may
 *  be NULL.
 *  Returns MYO_OK; MYO_E_INVALID for a bad argument or a failing callback; MYO_E_NOMEM;
 *  MYO_E_NUMERIC when u or the state goes non-finite, the step size underflows, max_steps is
 *  reached or the branch keeps switching without the time advancing (err says which, and at
 *  what time). */
enum myo_status myo_simulate(const struct myo_muscle *muscles, int n, const double *breaks,
                             int n_segments, myo_sim_excitation_fn u, void *user, const double *x0,
                             const double *out_t, int n_out, double *out_x,
                             const struct myo_sim_settings *settings, struct myo_sim_stats *stats,
                             struct myo_error *err);

#endif
