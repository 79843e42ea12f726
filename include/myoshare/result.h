/* myoshare/result.h — what a solve returns: excitations, fibre trajectories, indices, checks.
 *
 * Ownership: a struct myo_result is caller storage. myo_solve() fills it; its arrays are heap
 * memory owned by the result and released by myo_result_deinit() (safe on a zeroed or already
 * deinitialised result). Strings from myo_outcome_str() are static.
 *
 * How a solve ended (enum myo_outcome) is not an API error: an infeasible horizon is an answer.
 */
#ifndef MYOSHARE_RESULT_H
#define MYOSHARE_RESULT_H

#include <stdbool.h>

#include "myoshare/problem.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MYO_OUTCOME_LIST(X)                                                                        \
    X(MYO_OUTCOME_OPTIMAL, "optimal")                                                              \
    X(MYO_OUTCOME_ACCEPTABLE, "acceptable")                                                        \
    X(MYO_OUTCOME_INFEASIBLE, "infeasible")                                                        \
    X(MYO_OUTCOME_ITERATION_LIMIT, "iteration_limit")                                              \
    X(MYO_OUTCOME_TIME_LIMIT, "time_limit")                                                        \
    X(MYO_OUTCOME_CANCELLED, "cancelled")                                                          \
    X(MYO_OUTCOME_ERROR, "error")

enum myo_outcome {
#define MYO_X_ENUM(name, text) name,
    MYO_OUTCOME_LIST(MYO_X_ENUM)
#undef MYO_X_ENUM
};

const char *myo_outcome_str(enum myo_outcome outcome);

/** Table 2 indices: int Mf^p dt and int a^p dt, in seconds. */
struct myo_indices {
    double fatigue_s;
    double activation_s;
};

struct myo_muscle_series {
    char name[MYO_NAME_MAX];
    double *excitation; /**< u(t), [0, 1] */
    double *active;     /**< Ma */
    double *resting;    /**< Mr = 1 - Ma - Mf */
    double *fatigued;   /**< Mf */
    double *activation; /**< a(Ma), eq. (3) */
    double *force_n;    /**< F, eq. (2) and (8) */
    struct myo_indices indices;
};

struct myo_solver_report {
    enum myo_outcome status;
    char message[MYO_ERROR_MESSAGE_MAX]; /**< why, in words (always set) */
    int iterations;                      /**< Ipopt iterations, summed over refinement passes */
    double objective; /**< the objective of the request, without regularization */
    double wall_time_s;
    double eval_time_s; /**< of wall_time_s, inside the model's callbacks (f, g, derivatives);
                             the rest of the optimizer's time is mostly its linear algebra */
    double constraint_violation; /**< largest violation of the transcribed constraints */
    const char *method;          /**< static string: "collocation", "fourier", "static" */
    int intervals;               /**< final grid, after mesh refinement */
    int refinements;             /**< mesh refinement passes done */
    int variables;
    int constraints;
    /** static string: the factorization of the last solve, "frontal" or "mumps"; NULL
     *  (written "none") when no optimizer ran (static_activation) */
    const char *linear_solver;
};

#define MYO_VERIFICATION_MESSAGE_MAX 256
/** How far an excitation may exceed its stimulation limit (muscle max_excitation) and pass:
 *  the optimizer's own feasibility tolerance, far below what a stimulator resolves. */
#define MYO_EXCITATION_EXCESS_MAX 1e-6

/** The returned excitations re-simulated with the exact piecewise model (paper eq. 4-7) by an
 *  adaptive integrator that locates the regime switches of the drive C. Its moment residual is
 *  the re-simulation's; myo_result.moment_residual_nm is the returned trajectory's own. */
struct myo_verification {
    double max_state_error;           /**< max over muscles and samples of |x_sim - x_returned| */
    double max_moment_residual_nm;    /**< max |sum F R - w d sin(theta)| of the re-simulation
                                           after settle_s */
    double max_relative_moment_error; /**< the same divided by the demand */
    double moment_error_threshold;    /**< passed needs max_relative_moment_error <= this: 1 %
                                           (collocation), the band + 0.5 % (Fourier); not the
                                           solver's band, which the optimizer keeps at its
                                           grid points */
    double state_error_threshold;     /**< passed needs max_state_error <= this (1e-3) */
    double settle_s;                  /**< residuals before this time are not counted (1 s) */
    double max_partition_error;       /**< max |Ma + Mr + Mf - 1| of the simulation */
    /** max over muscles and time of u_i(t) - max_excitation_i, 0 when every excitation keeps
     *  its stimulation limit; passed needs it <= MYO_EXCITATION_EXCESS_MAX */
    double max_excitation_excess;
    int steps;           /**< integrator steps */
    int regime_switches; /**< located switches of C */
    bool passed;         /**< both errors within their thresholds, and no excitation above its limit
                              by more than MYO_EXCITATION_EXCESS_MAX */
    char message[MYO_VERIFICATION_MESSAGE_MAX]; /**< the verdict in words, thresholds named */
};

/** The schedule of one stimulation channel (the muscle's request member stimulation): the value
 *  the stimulator sends at each update instant of struct myo_stimulation_set. */
struct myo_channel_schedule {
    char channel[MYO_NAME_MAX]; /**< as requested: a name, or a number in decimal */
    bool channel_is_number;
    int muscle;                      /**< index into myo_result.muscles */
    double frequency_hz;             /**< the pulse frequency, copied from the request */
    enum myo_stim_quantity quantity; /**< pulse width (us) or current (mA) */
    double *excitation;              /**< u at the update instants, [0, 1] */
    double *value;                   /**< what is sent: 0 (off) or the linear map of u */
};

/** The stimulation schedules, sampled at the stimulator's update rate: instants j / rate_hz,
 *  j = 0 .. n_samples - 1, up to the end of the returned plan. n_channels = 0 (and NULL
 *  arrays) when no muscle has a channel. */
/** The schedules as a stimulator delivers them, re-simulated with the exact model: every
 *  channel's excitation held from one update to the next (sample-and-hold; an update that is
 *  off sends no pulse, u = 0), a muscle without a channel following the plan (docs/model.md,
 *  stimulation schedules). */
struct myo_schedule_check {
    double max_relative_moment_error; /**< max |sum F R - demand| / demand after settle_s */
    double moment_error_threshold;    /**< passed needs the error within it: 1 % */
    double settle_s;                  /**< as verification.settle_s */
    bool passed;
    char message[MYO_VERIFICATION_MESSAGE_MAX];
};

struct myo_stimulation_set {
    double rate_hz;
    int n_samples;
    double *time_s;
    int n_channels;
    struct myo_channel_schedule channels[MYO_MUSCLES_MAX];
    struct myo_schedule_check delivered; /**< valid when n_channels > 0 */
};

struct myo_result {
    struct myo_solver_report solver;
    int n_samples;
    double *time_s;
    int n_muscles;
    struct myo_muscle_series muscles[MYO_MUSCLES_MAX];
    double *moment_residual_nm; /**< sum F R - demand at each sample of the returned trajectory
                                     (not re-simulated: see verification) */
    double demand_nm;
    int exponent;
    struct myo_indices indices; /**< sums over muscles */
    bool endurance_reached;     /**< true when the demand stops being producible in the horizon */
    double endurance_s;         /**< valid when endurance_reached */
    /** objective endurance: how long the static strategy (eq. 9) holds the load, beside
     *  endurance_s for comparison; valid when static_endurance_reached */
    bool static_endurance_reached;
    double static_endurance_s;
    struct myo_verification verification;
    /** The muscles' stimulation schedules (myo_result_fill_stimulation) */
    struct myo_stimulation_set stimulation;
};

/** The value a channel sends for excitation u: 0 (no pulse) for u <= MYO_STIM_OFF_MAX, else
 *  threshold + u (saturation - threshold), u clamped to 1 (docs/model.md, "Stimulation
 *  schedules"). */
double myo_stimulation_value(const struct myo_stimulation *stim, double u);

/** The update instants of the schedules for a plan that ends at end_s: count, and (when times
 *  != NULL) j / rate_hz for j = 0 .. count - 1, the last at or before end_s (within a relative
 *  1e-9). */
int myo_stimulation_times(double rate_hz, double end_s, double *times);

/** Excitations of every muscle at time t of the returned plan (u[0 .. n_muscles - 1]). */
typedef void (*myo_excitation_fn)(void *ctx, double t, double *u);

/** Fills result->stimulation for the muscles of problem that have a channel: the update
 *  instants up to end_s, the excitation there (from excitation(ctx, t, u)) and the channel's
 *  value (myo_stimulation_value). The arrays are owned by the result (myo_result_deinit). */
enum myo_status myo_result_fill_stimulation(const struct myo_problem *problem, double end_s,
                                            myo_excitation_fn excitation, void *ctx,
                                            struct myo_result *result, struct myo_error *err);

/** Zeroes a result so that deinit is safe. */
void myo_result_init(struct myo_result *result);
/** Frees the arrays and zeroes the result. */
void myo_result_deinit(struct myo_result *result);

#ifdef __cplusplus
}
#endif
#endif
