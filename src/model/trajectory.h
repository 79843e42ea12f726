/* src/model/trajectory.h — the solution as a continuous-time signal, and its exact dynamics.
 *
 * DESIGN: every strategy (optimized or static) is represented the same way: a grid t_0..t_N,
 * the fibre states (Ma, Mf) of each muscle at the nodes, and the drive C of eq. (7) held
 * constant over each interval. With C held, eqs. (4)-(6) are linear with constant input and
 * are integrated in closed form (myo_hold_map), so the states between nodes are known exactly
 * and the excitation that produces them is u(t) = Ma(t) + C/L, with L = Ld when C >= 0 and Lr
 * when C < 0 (eq. 7 solved for u). This module samples that signal onto the output grid and
 * computes the Table 2 indices; it owns the arrays of a struct myo_traj and nothing else.
 */
#ifndef MYO_MODEL_TRAJECTORY_H
#define MYO_MODEL_TRAJECTORY_H

#include "myoshare/problem.h"
#include "myoshare/result.h"

/** Exact one-step map of eqs. (4)-(6) with the drive c (1/s) held over a step of length h:
 *  Ma(h) = aa Ma + ac c;  Mf(h) = fa Ma + ff Mf + fc c. */
struct myo_hold_map {
    double aa, ac, fa, ff, fc;
};

void myo_hold_map_compute(const struct myo_fatigue_params *p, double h, struct myo_hold_map *map);

/** The first (d1) and second (d2) derivatives of the map's coefficients in the step h: what a
 *  transcription whose step lengths are unknowns (a free final time) differentiates. */
void myo_hold_map_dh(const struct myo_fatigue_params *p, double h, struct myo_hold_map *d1,
                     struct myo_hold_map *d2);

struct myo_traj {
    int n;         /* muscles */
    int intervals; /* N */
    double *t;     /* N + 1 nodes */
    double *ma;    /* (N + 1) * n, node-major: ma[k * n + i] */
    double *mf;    /* (N + 1) * n */
    double *drive; /* N * n: C in 1/s held over interval k */
};

enum myo_status myo_traj_init(struct myo_traj *traj, int n, int intervals, struct myo_error *err);
void myo_traj_deinit(struct myo_traj *traj);

/** Uniform grid over [0, horizon]. */
void myo_traj_uniform_grid(struct myo_traj *traj, double horizon_s);

/** The collocation's grid for a problem: uniform, except that from rest the end of the demand
 * ramp is a node (the demand has a kink there that no held drive can follow inside an
 * interval), with the intervals uniform on either side of it. With a profile every break of
 * myo_profile_breaks() is a node, the intervals shared between the pieces in proportion to
 * their lengths, at least one each (traj->drive serves as scratch and is left zero). */
void myo_traj_problem_grid(struct myo_traj *traj, const struct myo_problem *problem);

/** Interval k with t in [t_k, t_k+1) (the last interval for t >= t_N). */
int myo_traj_segment(const struct myo_traj *traj, double t);

/** Exact state of muscle i at time t within interval k. */
void myo_traj_state(const struct myo_traj *traj, const struct myo_muscle *muscles, int k, double t,
                    int i, double *ma, double *mf);

/** The excitation u_i(t) within interval k, clamped to [0, 1]. */
double myo_traj_excitation(const struct myo_traj *traj, const struct myo_muscle *muscles, int k,
                           double t, int i);

/** The demanded moment at time t (the ramp of an initial rest or given state, then
 *  w d sin theta), N m. With a profile, the demand of the phase at t; at a load step the phase
 *  that ends there, unless it is a rest (then the one that starts): a loaded phase holds on
 *  its closed interval. 0 in a rest phase. */
double myo_demand_at(const struct myo_problem *problem, double t);

/** The moment the initial state produces at t = 0 (rest: 0; holding: the demand; given: that
 *  of the given fractions), N m: where the ramp of myo_demand_at() starts. */
double myo_initial_moment_nm(const struct myo_problem *problem);

/* ---- task profiles (load.profile; docs/model.md, "Task profiles") ----
 * The phases, repeated when profile.repeat, laid end to end from t = 0 and cut at the horizon:
 * segment c P + j is phase j of cycle c, on [start, end). The step times are computed by one
 * formula (cycle c x cycle length + the phase's offset), so a grid node placed at a step is
 * exactly that number and every lookup below classifies it the same way. */

/** How long after a step between two loads (neither a rest) the moment may move from the old
 *  demand to the new one, s (cut to half the new phase when that is shorter). */
#define MYO_TRANSITION_S 0.1

/** Demanded moment of profile phase j (eq. 14 with the phase's weight), N m. */
double myo_phase_demand_nm(const struct myo_problem *problem, int j);

/** The largest demand of the request (the profile's loaded phases, or the constant hold), N m. */
double myo_demand_max_nm(const struct myo_problem *problem);

/** Segments of the profile inside [0, horizon_s] (0 without a profile); a segment starting
 *  closer than MYO_INTERVAL_MIN_S to the horizon is dropped. Counted, not listed: it can be
 *  large for a validation to refuse. */
double myo_profile_segment_count(const struct myo_problem *problem, double horizon_s);

/** The grid breaks of the profile within (0, horizon_s): the ramp's end, every load step and
 *  the end of every transition, increasing, into out[0..max-1] (NULL: counted only); returns
 *  how many there are. */
int myo_profile_breaks(const struct myo_problem *problem, double horizon_s, double *out, int max);

/** The segment of the profile at time t (within the horizon): its phase (the return value),
 *  start, end (INFINITY for the last phase without repeat) and the end of its transition
 *  (start when there is none; on the first segment, the end of the ramp). */
int myo_profile_segment_at(const struct myo_problem *problem, double t, double *start, double *end,
                           double *hold_from);

/** The moment the load asks for inside the grid interval (ta, tb), whose ends are breaks or lie
 *  between breaks: [lo, hi] in N m, lo == hi except during a transition (lo and hi the two
 *  demands) and equal to myo_demand_at() at the midpoint during a ramp. Returns false in a
 *  rest phase: the muscles are free, no band. *ref is the demand a relative band is taken of:
 *  the phase's (the larger of a transition's two; on the ramp, the first phase's). Without a
 *  profile: myo_demand_at(midpoint), and ref the load's demand. */
bool myo_demand_range(const struct myo_problem *problem, double ta, double tb, double *lo,
                      double *hi, double *ref);

/** Samples the trajectory onto the output grid and fills time_s, the muscle series, the moment
 *  residual, the indices and demand_nm of result (allocating its arrays). */
enum myo_status myo_traj_fill_result(const struct myo_traj *traj, const struct myo_problem *problem,
                                     struct myo_result *result, struct myo_error *err);

/** Allocates the sample arrays of result for count samples and names its muscles (the arrays
 *  are then owned by the result: myo_result_deinit() frees them, also after a failure). */
enum myo_status myo_result_alloc_samples(const struct myo_problem *problem, int count,
                                         struct myo_result *result, struct myo_error *err);

/** Output sample times for a problem: count, and (when times != NULL) the values. */
int myo_output_times(const struct myo_problem *problem, const struct myo_traj *traj, double *times);

#endif
