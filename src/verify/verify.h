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

/** The plan's excitations u[0 .. n-1] at time t, from the piece of the plan that holds t_ref
 *  (a time strictly inside the current segment: at a break of the plan, where u may jump, t is
 *  an end of the segment and t_ref says which side). */
typedef void (*myo_plan_fn)(void *ctx, double t, double t_ref, double *u);

/** Re-simulates result->stimulation as delivered (struct myo_schedule_check) from the result's
 *  first sample, on segments that break at every update and at every break of the plan
 *  (plan_breaks[0 .. n_plan_intervals], which end where the schedule does), and fills
 *  result->stimulation.delivered. Nothing to do without channels. */
enum myo_status myo_verify_schedule(const struct myo_problem *problem, const double *plan_breaks,
                                    int n_plan_intervals, myo_plan_fn plan, void *ctx,
                                    struct myo_result *result, struct myo_error *err);

/** myo_verify_schedule() for a plan given as a trajectory (collocation, static strategy). */
enum myo_status myo_verify_schedule_traj(const struct myo_problem *problem,
                                         const struct myo_traj *traj, struct myo_result *result,
                                         struct myo_error *err);

#endif
