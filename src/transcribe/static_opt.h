/* src/transcribe/static_opt.h — the classical instant-by-instant strategy (paper eq. 9), simulated
 * forward through the fatigue model on a grid. It is the `static_activation` objective, the
 * initial guess of the dynamic ones, and a lower bound on how long the load can be held. */
#ifndef MYO_TRANSCRIBE_STATIC_OPT_H
#define MYO_TRANSCRIBE_STATIC_OPT_H

#include "model/trajectory.h"
#include "myoshare/problem.h"

/** Static allocation at one instant: minimises sum a_i^p subject to
 *  sum_i gain_i (1 - Mf_i) a_i = demand and 0 <= Ma_i <= top_i, top_i = min(1 - Mf_i, ma_cap_i)
 *  (ma_cap NULL: 1 - Mf_i; the static strategy passes the Ma a stimulation limit lets a muscle
 *  reach). Writes the Ma_i that realise it into ma. Returns the capacity margin
 *  sum_i gain_i (1 - Mf_i) a_i(top_i) - demand: when negative the demand cannot be met and
 *  every muscle is at its maximum. */
double myo_static_allocate(const struct myo_problem *problem, const double *mf,
                           const double *ma_cap, double demand, double *ma);

/** Fills traj (its grid set) with the static strategy. *endurance_s is the first time at which
 *  the demand cannot be produced, or a negative number when it can through the horizon. */
void myo_static_strategy(const struct myo_problem *problem, struct myo_traj *traj,
                         double *endurance_s);

#endif
