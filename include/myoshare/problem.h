/* myoshare/problem.h — what a job asks: the muscles, the load, the objective, the numerics.
 *
 * Ownership: struct myo_problem is plain caller storage with fixed-size arrays: no pointers,
 * nothing to free. myo_problem_default() fills every field that has a default; the muscles are
 * the caller's to add (or a preset's, through myo_preset_apply()). The library keeps no pointer
 * to a problem after a call returns. Strings from *_str() are static.
 *
 * Units are SI and named in the field (f0max_n, moment_arm_m, horizon_s). Symbols follow the
 * paper (kf, kr, ld, lr, ma, mr, mf).
 */
#ifndef MYOSHARE_PROBLEM_H
#define MYOSHARE_PROBLEM_H

#include <stdbool.h>

#include "myoshare/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Hard ceiling of the fixed arrays; the configurable limit (struct myo_limits) is lower. */
#define MYO_MUSCLES_MAX 64
#define MYO_NAME_MAX 32
#define MYO_FOURIER_ORDER_MAX 50
/* solver.moment_band: the range a request may ask for (the default is the widest) */
#define MYO_MOMENT_BAND_MIN 1e-4
#define MYO_MOMENT_BAND_MAX 2e-3
/* What the solver can take, whatever the configured limits (myo_problem_validate): a horizon
 * of at least 1 ms; a grid interval (horizon_s / intervals) and a rest ramp of at least 1 us,
 * far below any physiological time scale (ld, lr <= 1000/s) and far above where the grid's
 * breaks stop being distinct numbers; and, for the Fourier series, a highest harmonic the
 * grid samples at least twice a period: order omega0 horizon_s / intervals <= pi. */
#define MYO_HORIZON_MIN_S 1e-3
#define MYO_INTERVAL_MIN_S 1e-6
/** Hard ceiling of load.profile's phases (the configurable limit, myo_limits.max_phases, is
 *  lower). */
#define MYO_PHASES_MAX 256

/** Three-compartment fatigue model rates (Xia & Frey-Law 2008; paper Table 1), all 1/s. */
struct myo_fatigue_params {
    double kf; /**< fatigue rate, default 0.016 */
    double kr; /**< recovery rate, default 0.0024 */
    double ld; /**< development (recruitment) rate, default 60 */
    double lr; /**< relaxation rate, default 60 */
};

enum myo_recruitment_order {
    MYO_RECRUIT_NORMAL = 0, /**< size principle, paper eq. (3): a = A Ma^2 + B Ma (convex) */
    MYO_RECRUIT_REVERSE,    /**< FES, paper Fig. 2b: the mirrored curve (2A + B) Ma - A Ma^2 */
};

struct myo_recruitment {
    enum myo_recruitment_order order;
    double a; /**< A of eq. (3), default 0.5 */
    double b; /**< B of eq. (3), default 0.5 */
};

/** What a stimulation channel modulates to grade the excitation u. */
enum myo_stim_quantity {
    MYO_STIM_PULSE_WIDTH = 0, /**< pulse width in us (the current fixed) */
    MYO_STIM_CURRENT,         /**< pulse amplitude in mA (the pulse width fixed) */
};

/* The ranges a channel may take (myo_problem_validate; docs/model.md, "Stimulation
 * schedules"): pulse frequencies of FES, the pulse widths and currents of surface and
 * implanted stimulators with a margin, and the stimulator's update rate. */
#define MYO_STIM_FREQUENCY_MAX_HZ 200.0
#define MYO_STIM_PULSE_WIDTH_MAX_US 1000.0
#define MYO_STIM_CURRENT_MAX_MA 200.0
#define MYO_STIM_RATE_MAX_HZ 1000.0
#define MYO_STIM_RATE_DEFAULT_HZ 50.0
/** An excitation at or below this is "off" (no pulse, value 0): the optimizer's feasibility
 *  tolerance (MYO_EXCITATION_EXCESS_MAX), so a muscle the plan leaves at rest does not get
 *  threshold pulses from round-off. */
#define MYO_STIM_OFF_MAX 1e-6

/** muscles[i].stimulation: the channel that stimulates the muscle. The stimulator sends u = 0
 *  (at or below MYO_STIM_OFF_MAX) as no pulse (value 0) and u in (0, 1] as
 *  threshold + u (saturation - threshold), the linear recruitment curve of FES practice. */
struct myo_stimulation {
    bool enabled;               /**< the muscle has a channel (the JSON member is present) */
    char channel[MYO_NAME_MAX]; /**< its name, or its number in decimal (channel_is_number) */
    bool channel_is_number;
    double frequency_hz;             /**< pulse frequency, (0, MYO_STIM_FREQUENCY_MAX_HZ] */
    enum myo_stim_quantity quantity; /**< what is modulated */
    double threshold;                /**< the value where force begins (u -> 0+), us or mA */
    double saturation;               /**< the value of full recruitment (u = 1), > threshold */
};

/** The most coefficients of a moment arm's polynomial (degree 7). */
#define MYO_ARM_COEF_MAX 8

/** muscles[i].moment_arm_m given as a function of the elbow angle (docs/model.md, "Moment arms
 *  and posture"): R(theta) = sum_j coef_m[j] x^j, x = theta - origin, theta and origin in the
 *  stated unit, valid for theta in [range_lo, range_hi] (same unit). n_coef = 0: the arm is the
 *  constant moment_arm_m. The angle is fixed per request, so R is evaluated once per solve
 *  (myo_muscle_moment_arm_m); it enters no derivative. */
struct myo_moment_arm_fn {
    int n_coef;                      /**< 0 (constant arm) or 1 .. MYO_ARM_COEF_MAX */
    double coef_m[MYO_ARM_COEF_MAX]; /**< m per unit^j */
    bool radians;                    /**< the angle unit: radians, else degrees */
    double origin;                   /**< x = theta - origin, default 0 */
    double range_lo, range_hi;       /**< where the fit holds, default [0, 180] deg */
};

struct myo_muscle {
    char name[MYO_NAME_MAX];
    double f0max_n; /**< peak isometric force at rest, F0max of eq. (8) */
    /** R of eq. (1) at the hold angle; > 0 for a flexor. With arm.n_coef > 0, myo_solve()
     *  sets it from the polynomial (on its own copy); the caller's value is ignored. */
    double moment_arm_m;
    struct myo_moment_arm_fn arm;
    double fibre_length; /**< normalised fibre length for Thelen's fl, default 1 (optimal) */
    double
        fibre_velocity; /**< normalised fibre velocity (1 = vmax) for fv, default 0 (isometric) */
    /** Stimulation limit: the upper bound of the excitation u, in [0, 1] (default 1, no limit;
     *  0 for a muscle that is not stimulated). Every transcription, the static strategy and
     *  the verification respect it (docs/model.md, "Stimulation limits"). */
    double max_excitation;
    struct myo_fatigue_params fatigue;
    struct myo_recruitment recruitment;
    /** Optional stimulation channel; the result then carries its schedule (result.h). */
    struct myo_stimulation stimulation;
};

/** The forearm of paper eq. (1) and Table 1. */
struct myo_load {
    double weight_n;        /**< w: forearm + hand + held weight, default 118.78 */
    double com_distance_m;  /**< d: centre of mass distance from the elbow, default 0.279 */
    double inertia_kgm2;    /**< I about the elbow axis, default 1.052 */
    double elbow_angle_deg; /**< theta of eq. (1), default 90 */
};

enum myo_objective_kind {
    MYO_OBJECTIVE_ACTIVATION = 0, /**< J = sum_i int a_i^p dt, paper eq. (10) */
    MYO_OBJECTIVE_FATIGUE,        /**< J = sum_i int Mf_i^p dt, paper eq. (11) */
    MYO_OBJECTIVE_STATIC, /**< instant-by-instant min sum a_i^p (eq. 9), simulated forward */
    /** the longest hold: max T such that the load is held on [0, T], T <= horizon_s (a free
     *  final time, collocation, holding) */
    MYO_OBJECTIVE_ENDURANCE,
};

struct myo_objective {
    enum myo_objective_kind kind;
    int exponent; /**< p, 2 or 3 (default 3) */
    /** Weight of a small penalty on the drive, which makes the excitation unique where the
     *  objective ignores it (default 1e-6; 0 disables). Reported objective excludes it. */
    double regularization;
};

enum myo_method {
    MYO_METHOD_COLLOCATION = 0, /**< exact discretization with the drive held per interval */
    MYO_METHOD_FOURIER,         /**< paper eq. (12): u as a Fourier series of order n */
};

struct myo_discretization {
    enum myo_method method;
    int intervals;       /**< grid intervals over the horizon, default 300 */
    int order;           /**< Fourier order n, default 5 */
    double omega0_rad_s; /**< Fourier base frequency; 0 means the default pi / horizon */
};

enum myo_initial_kind {
    MYO_INITIAL_HOLDING = 0, /**< Mf(0) = 0, Ma(0) free: the load is already held at t = 0 */
    MYO_INITIAL_REST,        /**< Ma(0) = Mf(0) = 0, the demand ramps up linearly over ramp_s */
    /** Ma(0), Mf(0) given per muscle (a fatigued patient, the end of a previous treatment); the
     *  demand ramps linearly over ramp_s from the moment the given state produces (flat when it
     *  already holds the load) */
    MYO_INITIAL_GIVEN,
};

/** How far Ma + Mr + Mf of a given initial state may be from 1. */
#define MYO_INITIAL_SUM_TOL 1e-6

struct myo_initial_state {
    enum myo_initial_kind kind;
    double ramp_s; /**< rest and given: duration of the demand ramp, default 1 s */
    /** given only: the fibre fractions of muscle i at t = 0 (paper eqs. 4-6), n_given of them
     *  (validation: one per muscle, each in [0, 1], Ma + Mr + Mf = 1 within
     *  MYO_INITIAL_SUM_TOL, Ma within the muscle's max_excitation). Mr is checked, not used:
     *  the model carries Ma and Mf. */
    int n_given;
    double ma[MYO_MUSCLES_MAX], mr[MYO_MUSCLES_MAX], mf[MYO_MUSCLES_MAX];
};

struct myo_output_settings {
    /** Spacing of the returned samples; 0 (default) returns one sample per grid node. */
    double sample_interval_s;
    /** The stimulator's update rate, Hz, for the schedules of the muscles' channels: one value
     *  per channel every 1 / rate s; in (0, MYO_STIM_RATE_MAX_HZ], default 50. */
    double stimulation_rate_hz;
};

/** solver.linear_solver: what factorizes the optimizer's KKT systems. */
enum myo_linear_solver {
    MYO_LINEAR_AUTO,    /**< frontal for collocation with up to MYO_FRONTAL_MUSCLES_MAX muscles,
                             or up to MYO_FRONTAL_HUB_MUSCLES_MAX on at least
                             MYO_FRONTAL_HUB_INTERVALS_MIN intervals, else MUMPS (measured:
                             docs/performance.md) */
    MYO_LINEAR_FRONTAL, /**< our frontal LDL^T (src/linalg/frontal.c); collocation only */
    MYO_LINEAR_MUMPS,   /**< MUMPS, Ipopt's sparse multifrontal solver */
};

/** The most muscles for which `auto` chooses the frontal factorization on any grid. */
#define MYO_FRONTAL_MUSCLES_MAX 15
/** Beyond that, on grids of at least MYO_FRONTAL_HUB_INTERVALS_MIN intervals (where its hub
 *  order cuts the chain into windows, src/linalg/frontal.c), up to this many (not for the
 *  objective endurance). */
#define MYO_FRONTAL_HUB_MUSCLES_MAX 40
#define MYO_FRONTAL_HUB_INTERVALS_MIN 100

struct myo_solver_settings {
    double tolerance;    /**< Ipopt tol on the scaled problem, default 1e-8 */
    int max_iterations;  /**< default 3000 */
    double time_limit_s; /**< wall-clock budget of the whole solve, default 60 */
    /** Relative half-width of the band around the demand in which the moment must stay where
     *  the transcription does not hold it exactly: at every interval midpoint (collocation with
     *  two or more muscles), at every grid node (fourier). It bounds the continuous-time moment
     *  error; in [MYO_MOMENT_BAND_MIN, MYO_MOMENT_BAND_MAX] = [1e-4, 2e-3], default 0.002
     *  (0.2 %, the widest): a wider band was measured slower, and
     *  its error would reach the refinement threshold (0.5 %, solve.c). */
    double moment_band;
    enum myo_linear_solver linear_solver; /**< default MYO_LINEAR_AUTO */
    bool derivative_check; /**< run Ipopt's second-order derivative checker (tests) */
    /** Mesh sequencing: from this many collocation intervals on, the fatigue objective is solved
     *  first on the coarse grids of 30 and 300 intervals that are at least 3x coarser, each
     *  starting the next (fewer iterations on fine grids, but another local optimum, sometimes
     *  worse: the measurements are in src/optimize/solve.c); activation only when the static
     *  strategy fails inside the horizon, and only horizons up to 30 s (coarse intervals of at
     *  most 1 s). Default 1000; 0 turns it off. Like
     *  derivative_check, a library setting, not part of the request. */
    int sequence_min_intervals;
};

/** One phase of a task profile: the load held for duration_s, as a weight (paper eq. 1's w, N)
 *  or as a fraction of load.weight_n; a phase whose weight is 0 is a rest, the muscles free. */
struct myo_phase {
    double duration_s;
    double weight_n; /**< when by_fraction is false */
    double fraction; /**< of load.weight_n, in [0, 1], when by_fraction is true */
    bool by_fraction;
};

/** load.profile: the demand of eq. (14) piecewise constant in time (docs/model.md, "Task
 *  profiles"). n_phases = 0 (the default) is the constant hold of load.weight_n. */
struct myo_profile {
    int n_phases;
    bool repeat; /**< the phases repeat until the horizon */
    struct myo_phase phases[MYO_PHASES_MAX];
};

struct myo_problem {
    int n_muscles;
    struct myo_muscle muscles[MYO_MUSCLES_MAX];
    struct myo_load load;
    struct myo_objective objective;
    double horizon_s;
    struct myo_discretization discretization;
    struct myo_initial_state initial_state;
    struct myo_output_settings output;
    struct myo_solver_settings solver;
    struct myo_profile profile; /**< load.profile; n_phases = 0: the constant hold */
};

/** Operator-configurable ceilings that a request must respect (MYO_E_LIMIT otherwise). */
struct myo_limits {
    int max_muscles;         /**< default 64 (= MYO_MUSCLES_MAX) */
    int max_intervals;       /**< default 20000 */
    double max_horizon_s;    /**< default 3600 */
    double max_time_limit_s; /**< default 600 */
    int max_output_samples;  /**< default 200001 */
    /** samples x muscles of the result (its size: about 120 bytes of JSON each), default
     *  250000; 0 is no limit */
    long max_output_values;
    int max_phases; /**< phases of load.profile, default 64 (ceiling MYO_PHASES_MAX) */
};

/** Fills every default; n_muscles = 0. */
void myo_problem_default(struct myo_problem *problem);

/** The moment arm of muscle m at the elbow angle theta (degrees): moment_arm_m, or the
 *  polynomial of m->arm evaluated by Horner's rule at x = theta - origin in the arm's unit
 *  (exactly coef_m[0] where theta equals the origin). */
double myo_muscle_moment_arm_m(const struct myo_muscle *m, double elbow_angle_deg);

/** Sets every muscle's moment_arm_m from its arm function at load.elbow_angle_deg (muscles
 *  with a constant arm are left as they are). myo_solve() does it on its own copy. */
void myo_problem_resolve_arms(struct myo_problem *problem);

/** Fills a muscle's defaults (Table 1 rates, normal recruitment A = B = 0.5, optimal length). */
void myo_muscle_default(struct myo_muscle *muscle);

void myo_limits_default(struct myo_limits *limits);
/** The largest problem the library itself takes (the arrays' sizes; no operator's policy):
 *  what myo_solve() and the daemon's workers validate against, the caller having applied its
 *  own limits when it decoded the request. */
void myo_limits_ceiling(struct myo_limits *limits);

/** Checks every field against its range and the limits; appends one error per bad field, with
 *  the JSON pointer of the request field, and returns MYO_OK, MYO_E_INVALID or MYO_E_LIMIT (the
 *  code of the first error). limits may be NULL for the defaults. */
enum myo_status myo_problem_validate(const struct myo_problem *problem,
                                     const struct myo_limits *limits,
                                     struct myo_error_list *errors);

/** Demanded elbow moment w d sin(theta) of paper eq. (14), N m. */
double myo_problem_demand_nm(const struct myo_problem *problem);

/** The weight of phase j of the profile, N (its fraction of load.weight_n, or its weight_n). */
double myo_phase_weight_n(const struct myo_problem *problem, int j);

/** A named muscle set with its limb, e.g. "elbow-flexors". */
struct myo_preset {
    const char *name;
    const char *description;
    const char *source;
    int n_muscles;
    const struct myo_muscle *muscles;
    struct myo_load load;
};

int myo_preset_count(void);
/** i-th preset, or NULL when out of range. Static storage. */
const struct myo_preset *myo_preset_get(int i);
/** Preset by name, or NULL. */
const struct myo_preset *myo_preset_find(const char *name);
/** Copies the preset's muscles and load into problem (replacing both). */
void myo_preset_apply(const struct myo_preset *preset, struct myo_problem *problem);

const char *myo_objective_kind_str(enum myo_objective_kind kind);
const char *myo_method_str(enum myo_method method);
const char *myo_initial_kind_str(enum myo_initial_kind kind);
const char *myo_recruitment_order_str(enum myo_recruitment_order order);
const char *myo_linear_solver_str(enum myo_linear_solver solver);

#ifdef __cplusplus
}
#endif
#endif
