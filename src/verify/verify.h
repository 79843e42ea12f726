/* src/verify/verify.h — re-simulation of a returned strategy with the exact model. */
#ifndef MYO_VERIFY_VERIFY_H
#define MYO_VERIFY_VERIFY_H

#include "model/trajectory.h"
#include "myoshare/result.h"

/** Re-simulates the excitations of traj with the exact piecewise model of eqs. (4)-(7)
 *  (simulate.c: adaptive, regime switches located) from traj's initial state, and compares
 *  states and moment with traj at the nodes and `checks_per_interval` interior points of every
 *  interval. Fills result->verification. When interval_error is not NULL it receives, per
 *  interval, the largest relative moment error of the re-simulation there (for refinement). */
enum myo_status myo_verify(const struct myo_problem *problem, const struct myo_traj *traj,
                           int checks_per_interval, struct myo_verification *out,
                           double *interval_error, struct myo_error *err);

/** Residuals before this time are not counted (verification.settle_s): 1 s from rest and from
 *  a given state that does not hold the load yet (the ramp), 0 otherwise. */
double myo_verify_settle_s(const struct myo_problem *problem);

/** Judges a filled verification against its thresholds: sets moment_error_threshold,
 *  state_error_threshold, passed and a message that names the measured errors, both thresholds
 *  and the solver's band (a different number: the optimizer keeps band at its grid points).
 *  what ("" or e.g. "Fourier order 5, ") is put before the message's measurement. */
void myo_verification_judge(struct myo_verification *v, const char *what, double threshold,
                            double state_threshold, double band);

#endif
