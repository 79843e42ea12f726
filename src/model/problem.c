/* src/model/problem.c — problem defaults, validation and the muscle presets (see
 * myoshare/problem.h).
 *
 * DESIGN: stateless. The presets are const tables; everything else works on caller storage.
 * myo_problem_validate() is the single authority on what a problem may contain: the codec
 * decodes JSON and then calls it, myo_solve() calls it again, so a problem built in C gets the
 * same checks as one that arrived over HTTP. Every error names the RFC 6901 pointer of the
 * request field (the JSON names, e.g. /muscles/0/fibre_length_norm), never the C name.
 * No I/O: messages are formatted into the caller's error list.
 */
#include "myoshare/problem.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "trajectory.h"

/* Table 1 of the paper (Xia & Frey-Law 2008 rates; 95 kg male holding 10 kg at 90 deg). */
#define TABLE1_KF 0.016
#define TABLE1_KR 0.0024
#define TABLE1_LD 60.0
#define TABLE1_LR 60.0
#define TABLE1_WEIGHT_N 118.78
#define TABLE1_COM_DISTANCE_M 0.279
#define TABLE1_INERTIA_KGM2 1.052
#define TABLE1_ELBOW_ANGLE_DEG 90.0

void myo_muscle_default(struct myo_muscle *muscle)
{
    memset(muscle, 0, sizeof *muscle);
    muscle->fibre_length = 1.0;
    muscle->fibre_velocity = 0.0;
    muscle->max_excitation = 1.0;
    muscle->fatigue.kf = TABLE1_KF;
    muscle->fatigue.kr = TABLE1_KR;
    muscle->fatigue.ld = TABLE1_LD;
    muscle->fatigue.lr = TABLE1_LR;
    /* paper eq. (3), normal (size-principle) order */
    muscle->recruitment.order = MYO_RECRUIT_NORMAL;
    muscle->recruitment.a = 0.5;
    muscle->recruitment.b = 0.5;
}

double myo_muscle_moment_arm_m(const struct myo_muscle *m, double elbow_angle_deg)
{
    const struct myo_moment_arm_fn *f = &m->arm;
    if (f->n_coef <= 0)
        return m->moment_arm_m;
    double theta = f->radians ? elbow_angle_deg * (M_PI / 180.0) : elbow_angle_deg;
    double x = theta - f->origin;
    int n = f->n_coef < MYO_ARM_COEF_MAX ? f->n_coef : MYO_ARM_COEF_MAX;
    /* Horner; at the origin x = 0 and every step adds 0 * (...): R = coef_m[0] exactly */
    double r = f->coef_m[n - 1];
    for (int j = n - 2; j >= 0; j--)
        r = f->coef_m[j] + x * r;
    return r;
}

void myo_problem_resolve_arms(struct myo_problem *problem)
{
    for (int i = 0; i < problem->n_muscles && i < MYO_MUSCLES_MAX; i++) {
        struct myo_muscle *m = &problem->muscles[i];
        if (m->arm.n_coef > 0)
            m->moment_arm_m = myo_muscle_moment_arm_m(m, problem->load.elbow_angle_deg);
    }
}

void myo_problem_default(struct myo_problem *problem)
{
    /* memset first: padding and unused muscle slots are zero, so two problems with the same
     * fields compare equal with memcmp (the codec's round-trip tests rely on it) */
    memset(problem, 0, sizeof *problem);
    problem->n_muscles = 0;
    problem->load.weight_n = TABLE1_WEIGHT_N;
    problem->load.com_distance_m = TABLE1_COM_DISTANCE_M;
    problem->load.inertia_kgm2 = TABLE1_INERTIA_KGM2;
    problem->load.elbow_angle_deg = TABLE1_ELBOW_ANGLE_DEG;
    problem->objective.kind = MYO_OBJECTIVE_ACTIVATION;
    problem->objective.exponent = 3;
    problem->objective.regularization = 1e-6;
    problem->horizon_s = 0.0; /* required: 0 means "not given" */
    problem->discretization.method = MYO_METHOD_COLLOCATION;
    problem->discretization.intervals = 300;
    problem->discretization.order = 5;
    problem->discretization.omega0_rad_s = 0.0; /* 0 means pi / horizon_s */
    problem->initial_state.kind = MYO_INITIAL_HOLDING;
    problem->initial_state.ramp_s = 1.0;
    problem->output.sample_interval_s = 0.0; /* one sample per grid node */
    problem->output.stimulation_rate_hz = MYO_STIM_RATE_DEFAULT_HZ;
    problem->solver.tolerance = 1e-8;
    problem->solver.max_iterations = 3000;
    problem->solver.time_limit_s = 60.0;
    problem->solver.moment_band = MYO_MOMENT_BAND_MAX;
    problem->solver.linear_solver = MYO_LINEAR_AUTO;
    problem->solver.derivative_check = false;
    problem->solver.sequence_min_intervals = 1000; /* fatigue from 1000 intervals: solve.c */
}

void myo_limits_default(struct myo_limits *limits)
{
    limits->max_muscles = MYO_MUSCLES_MAX;
    limits->max_intervals = 20000;
    limits->max_horizon_s = 3600.0;
    limits->max_time_limit_s = 600.0;
    limits->max_output_samples = 200001;
    limits->max_output_values = 250000;
    limits->max_phases = 64;
}

void myo_limits_ceiling(struct myo_limits *limits)
{
    limits->max_muscles = MYO_MUSCLES_MAX;
    limits->max_intervals = INT_MAX;
    limits->max_horizon_s = DBL_MAX;
    limits->max_time_limit_s = DBL_MAX;
    limits->max_output_samples = INT_MAX;
    limits->max_output_values = 0;
    limits->max_phases = MYO_PHASES_MAX;
}

double myo_problem_demand_nm(const struct myo_problem *problem)
{
    return myo_model_demand_nm(&problem->load);
}

double myo_phase_weight_n(const struct myo_problem *problem, int j)
{
    const struct myo_phase *ph = &problem->profile.phases[j];
    return ph->by_fraction ? ph->fraction * problem->load.weight_n : ph->weight_n;
}

/* ---- presets ---------------------------------------------------------------------------- */

#define MUSCLE(nm, f0, r, c1, c2, c3)                                                              \
    {                                                                                              \
        .name = nm, .f0max_n = f0, .moment_arm_m = r,                                              \
        .arm = {.n_coef = 4,                                                                       \
                .coef_m = {r, c1, c2, c3},                                                         \
                .origin = 90.0,                                                                    \
                .range_lo = 0.0,                                                                   \
                .range_hi = PIGEON_RANGE_HI_DEG},                                                  \
        .fibre_length = 1.0, .fibre_velocity = 0.0, .max_excitation = 1.0,                         \
        .fatigue = {TABLE1_KF, TABLE1_KR, TABLE1_LD, TABLE1_LR},                                   \
        .recruitment = {MYO_RECRUIT_NORMAL, 0.5, 0.5},                                             \
    }

/* Garner & Pandy 2003 peak isometric forces; moment arms as functions of the elbow angle,
 * Pigeon, Yahia & Feldman 1996 (docs/model.md, "Moment arms and posture"). Pigeon's cubics in
 * the flexion angle theta [deg], R = a0 + a1 theta + a2 theta^2 + a3 theta^3 [mm], re-expanded
 * about 90 deg: R = c0 + c1 x + c2 x^2 + c3 x^3, x = theta - 90, with c1 = a1 + 180 a2 +
 * 24300 a3, c2 = a2 + 270 a3, c3 = a3, and c0 the paper's Table 1 arm (SPEC §1), which is
 * Pigeon's R(90) rounded to 0.1 mm (48.28, 30.33, 68.67 mm; tests/unit/test_problem.c): at
 * 90 deg the arm is exactly Table 1's, so the paper's scenario is unchanged to the last bit.
 * The angle range is ours (the elbow's flexion range; the biceps' cubic turns negative at
 * 168 deg). The paper's own "modified" values are not published (SPEC §1). */
#define PIGEON_RANGE_HI_DEG 150.0
static const struct myo_muscle elbow_flexors[] = {
    /* biceps brachii: a = 14.660, 0.45322, 1.8047e-3, -2.9883e-5 */
    MUSCLE("BIC", 849.29, 0.0483, 5.19091e-5, -6.26371e-6, -2.9883e-8),
    /* brachialis: a = 5.5492, 0.23080, 2.3425e-3, -2.0530e-5 */
    MUSCLE("BRA", 583.76, 0.0303, 1.53571e-4, -3.2006e-6, -2.0530e-8),
    /* brachioradialis: a = 19.490, 0.16681, 10.084e-3, -6.5171e-5 */
    MUSCLE("BRD", 101.56, 0.0687, 3.982747e-4, -7.51217e-6, -6.5171e-8),
};

static const struct myo_preset presets[] = {
    {
        .name = "elbow-flexors",
        .description = "The paper's elbow flexors: biceps brachii (BIC), brachialis (BRA) and "
                       "brachioradialis (BRD) holding the forearm and a 10 kg load at 90 deg",
        .source =
            "peak forces Garner & Pandy 2003; moment arms against the elbow angle Pigeon et al. "
            "1996 (Table 1's at 90 deg); "
            "limb and rates: paper Table 1 (95 kg male + 10 kg load)",
        .n_muscles = (int)(sizeof elbow_flexors / sizeof elbow_flexors[0]),
        .muscles = elbow_flexors,
        .load = {TABLE1_WEIGHT_N, TABLE1_COM_DISTANCE_M, TABLE1_INERTIA_KGM2,
                 TABLE1_ELBOW_ANGLE_DEG},
    },
};

int myo_preset_count(void)
{
    return (int)(sizeof presets / sizeof presets[0]);
}

const struct myo_preset *myo_preset_get(int i)
{
    if (i < 0 || i >= myo_preset_count())
        return NULL;
    return &presets[i];
}

const struct myo_preset *myo_preset_find(const char *name)
{
    if (name == NULL)
        return NULL;
    for (int i = 0; i < myo_preset_count(); i++)
        if (strcmp(presets[i].name, name) == 0)
            return &presets[i];
    return NULL;
}

void myo_preset_apply(const struct myo_preset *preset, struct myo_problem *problem)
{
    int n = preset->n_muscles < MYO_MUSCLES_MAX ? preset->n_muscles : MYO_MUSCLES_MAX;
    memset(problem->muscles, 0, sizeof problem->muscles);
    for (int i = 0; i < n; i++)
        problem->muscles[i] = preset->muscles[i];
    problem->n_muscles = n;
    problem->load = preset->load;
}

/* ---- names -------------------------------------------------------------------------------- */

const char *myo_objective_kind_str(enum myo_objective_kind kind)
{
    switch (kind) {
    case MYO_OBJECTIVE_ACTIVATION:
        return "activation";
    case MYO_OBJECTIVE_FATIGUE:
        return "fatigue";
    case MYO_OBJECTIVE_STATIC:
        return "static_activation";
    case MYO_OBJECTIVE_ENDURANCE:
        return "endurance";
    }
    return "unknown";
}

const char *myo_method_str(enum myo_method method)
{
    switch (method) {
    case MYO_METHOD_COLLOCATION:
        return "collocation";
    case MYO_METHOD_FOURIER:
        return "fourier";
    }
    return "unknown";
}

const char *myo_initial_kind_str(enum myo_initial_kind kind)
{
    switch (kind) {
    case MYO_INITIAL_HOLDING:
        return "holding";
    case MYO_INITIAL_REST:
        return "rest";
    case MYO_INITIAL_GIVEN:
        return "given";
    }
    return "unknown";
}

const char *myo_recruitment_order_str(enum myo_recruitment_order order)
{
    switch (order) {
    case MYO_RECRUIT_NORMAL:
        return "normal";
    case MYO_RECRUIT_REVERSE:
        return "reverse";
    }
    return "unknown";
}

const char *myo_linear_solver_str(enum myo_linear_solver solver)
{
    switch (solver) {
    case MYO_LINEAR_AUTO:
        return "auto";
    case MYO_LINEAR_FRONTAL:
        return "frontal";
    case MYO_LINEAR_MUMPS:
        return "mumps";
    }
    return "unknown";
}

/* ---- validation --------------------------------------------------------------------------- */

struct vctx {
    struct myo_error_list *list; /* may be NULL */
    enum myo_status first;       /* code of the first error of this call */
};

static void fail(struct vctx *v, enum myo_status code, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void fail(struct vctx *v, enum myo_status code, const char *pointer, const char *fmt, ...)
{
    if (v->first == MYO_OK)
        v->first = code;
    va_list ap;
    va_start(ap, fmt);
    myo_error_list_vadd(v->list, code, pointer, fmt, ap);
    va_end(ap);
}

/* Shortest decimal text that reads back as x (as the codec prints it), for messages. */
static const char *num(char buf[32], double x)
{
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, 32, "%.*g", prec, x);
        if (!isfinite(x) || strtod(buf, NULL) == x)
            break;
    }
    return buf;
}

enum { CLOSED = 0, OPEN_LO = 1, OPEN_HI = 2, OPEN = 3 };

/* Checks lo <(=) x <(=) hi. A value above hi gets code_above (MYO_E_LIMIT for operator limits),
 * any other failure MYO_E_INVALID. Returns whether x passed. */
static bool check_range(struct vctx *v, const char *pointer, double x, double lo, double hi,
                        int open, enum myo_status code_above)
{
    char bx[32], blo[32], bhi[32];
    if (!isfinite(x)) {
        fail(v, MYO_E_INVALID, pointer, "must be a finite number, got %s", num(bx, x));
        return false;
    }
    bool lo_ok = (open & OPEN_LO) ? x > lo : x >= lo;
    bool hi_ok = (open & OPEN_HI) ? x < hi : x <= hi;
    if (lo_ok && hi_ok)
        return true;
    if (!hi_ok && code_above == MYO_E_LIMIT)
        fail(v, MYO_E_LIMIT, pointer, "must be at most %s (a configured limit), got %s",
             num(bhi, hi), num(bx, x));
    else
        fail(v, MYO_E_INVALID, pointer, "must be in %c%s, %s%c, got %s",
             (open & OPEN_LO) ? '(' : '[', num(blo, lo), num(bhi, hi), (open & OPEN_HI) ? ')' : ']',
             num(bx, x));
    return false;
}

static bool check_int(struct vctx *v, const char *pointer, int x, int lo, int hi,
                      enum myo_status code_above)
{
    if (x >= lo && x <= hi)
        return true;
    if (x > hi && code_above == MYO_E_LIMIT)
        fail(v, MYO_E_LIMIT, pointer, "must be at most %d (a configured limit), got %d", hi, x);
    else
        fail(v, MYO_E_INVALID, pointer, "must be an integer in [%d, %d], got %d", lo, hi, x);
    return false;
}

static bool name_char_ok(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
}

static void validate_name(struct vctx *v, const struct myo_problem *p, int i)
{
    char ptr[MYO_ERROR_POINTER_MAX];
    const char *name = p->muscles[i].name;
    snprintf(ptr, sizeof ptr, "/muscles/%d/name", i);
    if (memchr(name, '\0', MYO_NAME_MAX) == NULL) {
        fail(v, MYO_E_INVALID, ptr, "must be shorter than %d characters", MYO_NAME_MAX);
        return;
    }
    if (name[0] == '\0') {
        fail(v, MYO_E_INVALID, ptr, "must not be empty");
        return;
    }
    for (const char *c = name; *c != '\0'; c++) {
        if (!name_char_ok(*c)) {
            fail(v, MYO_E_INVALID, ptr,
                 "may contain only letters, digits, '_', '.' and '-' (character %d is not one)",
                 (int)(c - name) + 1);
            return;
        }
    }
    for (int j = 0; j < i; j++) {
        if (strncmp(p->muscles[j].name, name, MYO_NAME_MAX) == 0) {
            fail(v, MYO_E_INVALID, ptr, "duplicates the name of /muscles/%d (\"%s\")", j, name);
            return;
        }
    }
}

/* muscles[i].moment_arm_m as a polynomial in the elbow angle: its coefficients, unit, origin
 * and range, then the arm at the request's angle, which must lie in the range and give a
 * flexor's arm (0, 1] m. The angle is fixed per request, so that one value is every arm the
 * solve uses: a sweep over the angle checks each of its angles before anything runs. */
static void validate_arm_fn(struct vctx *v, const struct myo_problem *p, int i)
{
    const struct myo_moment_arm_fn *f = &p->muscles[i].arm;
    char ptr[MYO_ERROR_POINTER_MAX], b1[32], b2[32], b3[32], b4[32];
#define PTR(field) (snprintf(ptr, sizeof ptr, "/muscles/%d/moment_arm_m" field, i), ptr)
    if (!check_int(v, PTR("/coefficients_m"), f->n_coef, 1, MYO_ARM_COEF_MAX, MYO_E_INVALID))
        return;
    bool ok = true;
    for (int j = 0; j < f->n_coef; j++) {
        if (!isfinite(f->coef_m[j])) {
            snprintf(ptr, sizeof ptr, "/muscles/%d/moment_arm_m/coefficients_m/%d", i, j);
            fail(v, MYO_E_INVALID, ptr, "must be a finite number");
            ok = false;
        }
    }
    /* the unit's half turn: an elbow angle of eq. (1) lies in (0, 180) deg */
    double half = f->radians ? M_PI : 180.0;
    ok &= check_range(v, PTR("/origin"), f->origin, -2.0 * half, 2.0 * half, CLOSED, MYO_E_INVALID);
    bool lo_ok = check_range(v, PTR("/range/0"), f->range_lo, 0.0, half, CLOSED, MYO_E_INVALID);
    bool hi_ok = check_range(v, PTR("/range/1"), f->range_hi, 0.0, half, CLOSED, MYO_E_INVALID);
    if (lo_ok && hi_ok && !(f->range_lo < f->range_hi)) {
        fail(v, MYO_E_INVALID, PTR("/range"), "must be [low, high] with low < high, got [%s, %s]",
             num(b1, f->range_lo), num(b2, f->range_hi));
        hi_ok = false;
    }
    double theta = p->load.elbow_angle_deg;
    if (!ok || !lo_ok || !hi_ok || !isfinite(theta) || !(theta > 0.0 && theta < 180.0))
        return; /* the angle's own check reports a bad angle */
    double x = f->radians ? theta * (M_PI / 180.0) : theta;
    const char *unit = f->radians ? "rad" : "deg";
    if (x < f->range_lo || x > f->range_hi) {
        fail(v, MYO_E_INVALID, "/load/elbow_angle_deg",
             "%s deg (%s %s) is outside the range [%s, %s] %s of the moment arm of /muscles/%d",
             num(b1, theta), num(b3, x), unit, num(b2, f->range_lo), num(b4, f->range_hi), unit, i);
        return;
    }
    double r = myo_muscle_moment_arm_m(&p->muscles[i], theta);
    if (!(r > 0.0 && r <= 1.0))
        fail(v, MYO_E_INVALID, PTR(""),
             "gives %s m at the elbow angle %s deg: a flexor's arm must be in (0, 1] m", num(b1, r),
             num(b2, theta));
#undef PTR
}

static void validate_muscle(struct vctx *v, const struct myo_problem *p, int i)
{
    const struct myo_muscle *m = &p->muscles[i];
    char ptr[MYO_ERROR_POINTER_MAX];
#define PTR(field) (snprintf(ptr, sizeof ptr, "/muscles/%d/" field, i), ptr)
    validate_name(v, p, i);
    check_range(v, PTR("f0max_n"), m->f0max_n, 0.0, 1e5, OPEN_LO, MYO_E_INVALID);
    /* flexors only: the hold of eq. (14) is against gravity and every muscle pulls the same
     * way; an extensor (R < 0) would only ever oppose it */
    if (m->arm.n_coef == 0)
        check_range(v, PTR("moment_arm_m"), m->moment_arm_m, 0.0, 1.0, OPEN_LO, MYO_E_INVALID);
    else
        validate_arm_fn(v, p, i);
    check_range(v, PTR("fibre_length_norm"), m->fibre_length, 0.4, 1.6, CLOSED, MYO_E_INVALID);
    /* v = -1 is Vmax shortening, where Thelen's fv is 0: no force at all */
    check_range(v, PTR("fibre_velocity_norm"), m->fibre_velocity, -1.0, 1.0, OPEN_LO,
                MYO_E_INVALID);
    /* an excitation is a fraction of the full stimulus (eq. 7: u in [0, 1]) */
    check_range(v, PTR("max_excitation"), m->max_excitation, 0.0, 1.0, CLOSED, MYO_E_INVALID);
    check_range(v, PTR("fatigue/kf"), m->fatigue.kf, 0.0, 10.0, OPEN_LO, MYO_E_INVALID);
    check_range(v, PTR("fatigue/kr"), m->fatigue.kr, 0.0, 10.0, CLOSED, MYO_E_INVALID);
    check_range(v, PTR("fatigue/ld"), m->fatigue.ld, 0.0, 1000.0, OPEN_LO, MYO_E_INVALID);
    check_range(v, PTR("fatigue/lr"), m->fatigue.lr, 0.0, 1000.0, OPEN_LO, MYO_E_INVALID);
    const struct myo_recruitment *r = &m->recruitment;
    if (r->order != MYO_RECRUIT_NORMAL && r->order != MYO_RECRUIT_REVERSE)
        fail(v, MYO_E_INVALID, PTR("recruitment/order"),
             "must be \"normal\" or \"reverse\", got enum value %d", (int)r->order);
    bool a_ok = check_range(v, PTR("recruitment/a"), r->a, -10.0, 10.0, CLOSED, MYO_E_INVALID);
    bool b_ok = check_range(v, PTR("recruitment/b"), r->b, 0.0, 10.0, CLOSED, MYO_E_INVALID);
    if (a_ok && b_ok && !(2.0 * r->a + r->b > 0.0)) {
        /* a'(Ma) runs linearly from B to 2A + B (normal) or back (reverse): both ends >= 0 and
         * one > 0 make the activation strictly increasing on [0, 1], so it can be inverted */
        char ba[32], bb[32];
        fail(v, MYO_E_INVALID, PTR("recruitment/a"),
             "2a + b must be > 0 for an activation increasing on [0, 1], got a = %s, b = %s",
             num(ba, r->a), num(bb, r->b));
    }
#undef PTR
}

/* muscles[i].stimulation: a channel name like a muscle's, or a number; a pulse frequency; and
 * threshold < saturation of the modulated quantity within what stimulators deliver. */
static void validate_stimulation(struct vctx *v, const struct myo_problem *p, int i)
{
    const struct myo_stimulation *st = &p->muscles[i].stimulation;
    char ptr[MYO_ERROR_POINTER_MAX];
    if (!st->enabled)
        return;
#define PTR(field) (snprintf(ptr, sizeof ptr, "/muscles/%d/stimulation/" field, i), ptr)
    const char *name = st->channel;
    if (memchr(name, '\0', MYO_NAME_MAX) == NULL) {
        fail(v, MYO_E_INVALID, PTR("channel"), "must be shorter than %d characters", MYO_NAME_MAX);
    } else if (name[0] == '\0') {
        fail(v, MYO_E_INVALID, PTR("channel"), "must not be empty");
    } else {
        bool ok = true;
        for (const char *c = name; *c != '\0' && ok; c++)
            ok = name_char_ok(*c);
        if (!ok)
            fail(v, MYO_E_INVALID, PTR("channel"),
                 "may contain only letters, digits, '_', '.' and '-'");
        for (int j = 0; ok && j < i; j++) {
            const struct myo_stimulation *o = &p->muscles[j].stimulation;
            if (o->enabled && strncmp(o->channel, name, MYO_NAME_MAX) == 0) {
                fail(v, MYO_E_INVALID, PTR("channel"),
                     "duplicates the channel of /muscles/%d (\"%s\"): one channel stimulates "
                     "one muscle",
                     j, name);
                break;
            }
        }
    }
    check_range(v, PTR("frequency_hz"), st->frequency_hz, 0.0, MYO_STIM_FREQUENCY_MAX_HZ, OPEN_LO,
                MYO_E_INVALID);
    bool pw = st->quantity == MYO_STIM_PULSE_WIDTH;
    if (!pw && st->quantity != MYO_STIM_CURRENT) {
        fail(v, MYO_E_INVALID, PTR(""), "unknown stimulation quantity %d", (int)st->quantity);
        return;
    }
    double top = pw ? MYO_STIM_PULSE_WIDTH_MAX_US : MYO_STIM_CURRENT_MAX_MA;
    const char *q = pw ? "pulse_width_us" : "current_ma";
    char pt[MYO_ERROR_POINTER_MAX], ps[MYO_ERROR_POINTER_MAX];
    snprintf(pt, sizeof pt, "/muscles/%d/stimulation/%s/threshold", i, q);
    snprintf(ps, sizeof ps, "/muscles/%d/stimulation/%s/saturation", i, q);
    bool t_ok = check_range(v, pt, st->threshold, 0.0, top, CLOSED, MYO_E_INVALID);
    bool s_ok = check_range(v, ps, st->saturation, 0.0, top, OPEN_LO, MYO_E_INVALID);
    if (t_ok && s_ok && !(st->saturation > st->threshold)) {
        char bt[32], bs[32];
        fail(v, MYO_E_INVALID, ps,
             "must be above the threshold (%s): the excitation runs from threshold (u -> 0+) to "
             "saturation (u = 1), got %s",
             num(bt, st->threshold), num(bs, st->saturation));
    }
#undef PTR
}

/* A given initial state (initial_state.kind "given"): one value per muscle of each fraction,
 * each a fraction, the three summing to 1, and Ma within the muscle's stimulation limit (the
 * limit keeps Ma <= max_excitation at all times, docs/model.md). */
static void validate_given(struct vctx *v, const struct myo_problem *p, int n)
{
    const struct myo_initial_state *s = &p->initial_state;
    static const char *const names[3] = {"Ma", "Mr", "Mf"};
    char ptr[MYO_ERROR_POINTER_MAX], bx[32];
    if (s->n_given != n) {
        fail(v, MYO_E_INVALID, "/initial_state/Ma",
             "must give one value per muscle (%d), in the order of the muscles; got %d", n,
             s->n_given);
        return;
    }
    for (int i = 0; i < n; i++) {
        const double x[3] = {s->ma[i], s->mr[i], s->mf[i]};
        bool ok = true;
        for (int q = 0; q < 3; q++) {
            snprintf(ptr, sizeof ptr, "/initial_state/%s/%d", names[q], i);
            ok = check_range(v, ptr, x[q], 0.0, 1.0, CLOSED, MYO_E_INVALID) && ok;
        }
        if (!ok)
            continue;
        double sum = x[0] + x[1] + x[2];
        if (fabs(sum - 1.0) > MYO_INITIAL_SUM_TOL) {
            snprintf(ptr, sizeof ptr, "/initial_state/Mr/%d", i);
            fail(v, MYO_E_INVALID, ptr,
                 "Ma + Mr + Mf of muscle %d must be 1 within %g (the fibres are active, resting "
                 "or fatigued), got %s",
                 i, MYO_INITIAL_SUM_TOL, num(bx, sum));
        } else if (x[0] > p->muscles[i].max_excitation) {
            char bl[32];
            snprintf(ptr, sizeof ptr, "/initial_state/Ma/%d", i);
            fail(v, MYO_E_INVALID, ptr,
                 "Ma = %s is above the muscle's stimulation limit max_excitation = %s",
                 num(bx, x[0]), num(bl, p->muscles[i].max_excitation));
        }
    }
}

/* load.profile (docs/model.md, "Task profiles"): every phase a duration and a weight or a
 * fraction, the profile covering the horizon (repeated or not) within the configured limits,
 * and few enough load steps that the grid has a node at each with intervals between. */
static void validate_profile(struct vctx *v, const struct myo_problem *p,
                             const struct myo_limits *lim, bool horizon_ok, bool intervals_ok)
{
    const struct myo_profile *pr = &p->profile;
    char ptr[MYO_ERROR_POINTER_MAX], bx[32], bh[32];
    int max_phases = lim->max_phases < MYO_PHASES_MAX ? lim->max_phases : MYO_PHASES_MAX;
    if (pr->n_phases > max_phases) {
        fail(v, MYO_E_LIMIT, "/load/profile/phases",
             "must list at most %d phases (a configured limit), got %d", max_phases, pr->n_phases);
        return;
    }
    bool ok = true;
    double total = 0.0;
    for (int j = 0; j < pr->n_phases; j++) {
        const struct myo_phase *ph = &pr->phases[j];
#define PTR(field) (snprintf(ptr, sizeof ptr, "/load/profile/phases/%d/" field, j), ptr)
        ok = check_range(v, PTR("duration_s"), ph->duration_s, MYO_HORIZON_MIN_S,
                         lim->max_horizon_s, CLOSED, MYO_E_LIMIT) &&
             ok;
        if (ph->by_fraction)
            ok = check_range(v, PTR("fraction"), ph->fraction, 0.0, 1.0, CLOSED, MYO_E_INVALID) &&
                 ok;
        else
            ok = check_range(v, PTR("weight_n"), ph->weight_n, 0.0, 1e5, CLOSED, MYO_E_INVALID) &&
                 ok;
#undef PTR
        total += ph->duration_s;
    }
    if (!ok)
        return;
    if (total > lim->max_horizon_s) {
        fail(v, MYO_E_LIMIT, "/load/profile/phases",
             "last %s s in all, longer than the longest horizon of %s s (a configured limit)",
             num(bx, total), num(bh, lim->max_horizon_s));
        return;
    }
    if (!horizon_ok)
        return;
    if (!pr->repeat && total < p->horizon_s * (1.0 - 1e-12)) {
        fail(v, MYO_E_INVALID, "/load/profile/phases",
             "cover %s s, less than horizon_s = %s s: add a phase or set repeat to true",
             num(bx, total), num(bh, p->horizon_s));
        return;
    }
    if (!intervals_ok)
        return;
    /* a node at every step and at every transition's end, and at least two intervals a
     * segment on average (the transcription holds the drive constant over an interval) */
    double segments = myo_profile_segment_count(p, p->horizon_s);
    if (!(2.0 * segments <= (double)p->discretization.intervals))
        fail(v, MYO_E_LIMIT, "/discretization/intervals",
             "the profile makes %s phases within the horizon, each needing grid intervals "
             "(a node at every load step): use at least %s intervals, got %d",
             num(bx, segments), num(bh, 2.0 * segments), p->discretization.intervals);
    else if (myo_profile_breaks(p, p->horizon_s, NULL, 0) > p->discretization.intervals / 2)
        fail(v, MYO_E_LIMIT, "/discretization/intervals",
             "the profile's load steps, transitions and ramp make %d grid breaks: use at least "
             "%d intervals, got %d",
             myo_profile_breaks(p, p->horizon_s, NULL, 0),
             2 * myo_profile_breaks(p, p->horizon_s, NULL, 0), p->discretization.intervals);
    const struct myo_initial_state *s = &p->initial_state;
    if ((s->kind == MYO_INITIAL_REST || s->kind == MYO_INITIAL_GIVEN) &&
        myo_phase_weight_n(p, 0) > 0.0 && !(s->ramp_s < pr->phases[0].duration_s))
        fail(v, MYO_E_INVALID, "/initial_state/ramp_s",
             "the demand ramps up within the first phase of the profile: ramp_s must be shorter "
             "than its %s s, got %s",
             num(bx, pr->phases[0].duration_s), num(bh, s->ramp_s));
    if (p->discretization.method == MYO_METHOD_FOURIER)
        fail(v, MYO_E_UNSUPPORTED, "/load/profile",
             "method \"fourier\" holds one constant load (a finite series cannot follow a step of "
             "the demand); a task profile needs method \"collocation\"");
}

/* Samples the result will carry (see struct myo_output_settings). */
static double sample_count(const struct myo_problem *p)
{
    double si = p->output.sample_interval_s;
    if (si == 0.0)
        return (double)p->discretization.intervals + 1.0;
    /* the 1e-9 forgives horizons that are a multiple of the interval up to rounding */
    return floor(p->horizon_s / si + 1e-9) + 1.0;
}

enum myo_status myo_problem_validate(const struct myo_problem *problem,
                                     const struct myo_limits *limits, struct myo_error_list *errors)
{
    struct vctx v = {errors, MYO_OK};
    struct myo_limits lim;
    char bx[32], bh[32];
    const struct myo_problem *p = problem;
    if (limits != NULL)
        lim = *limits;
    else
        myo_limits_default(&lim);
    int max_muscles = lim.max_muscles < MYO_MUSCLES_MAX ? lim.max_muscles : MYO_MUSCLES_MAX;

    /* muscles */
    if (p->n_muscles < 1)
        fail(&v, MYO_E_INVALID, "/muscles", "must list at least one muscle, got %d", p->n_muscles);
    else if (p->n_muscles > max_muscles)
        fail(&v, MYO_E_LIMIT, "/muscles",
             "must list at most %d muscles (a configured limit), got %d", max_muscles,
             p->n_muscles);
    int n = p->n_muscles < 0 ? 0 : p->n_muscles > MYO_MUSCLES_MAX ? MYO_MUSCLES_MAX : p->n_muscles;
    for (int i = 0; i < n; i++)
        validate_muscle(&v, p, i);
    int n_channels = 0;
    for (int i = 0; i < n; i++) {
        validate_stimulation(&v, p, i);
        n_channels += p->muscles[i].stimulation.enabled ? 1 : 0;
    }

    /* load, paper eq. (1) and Table 1 */
    check_range(&v, "/load/weight_n", p->load.weight_n, 0.0, 1e5, OPEN_LO, MYO_E_INVALID);
    check_range(&v, "/load/com_distance_m", p->load.com_distance_m, 0.0, 2.0, OPEN_LO,
                MYO_E_INVALID);
    check_range(&v, "/load/inertia_kgm2", p->load.inertia_kgm2, 0.0, 100.0, OPEN_LO, MYO_E_INVALID);
    /* sin(theta) > 0: the load pulls the forearm down and the flexors hold it */
    check_range(&v, "/load/elbow_angle_deg", p->load.elbow_angle_deg, 0.0, 180.0, OPEN,
                MYO_E_INVALID);

    /* objective */
    const struct myo_objective *o = &p->objective;
    if (o->kind != MYO_OBJECTIVE_ACTIVATION && o->kind != MYO_OBJECTIVE_FATIGUE &&
        o->kind != MYO_OBJECTIVE_STATIC && o->kind != MYO_OBJECTIVE_ENDURANCE)
        fail(&v, MYO_E_INVALID, "/objective/kind",
             "must be \"activation\", \"fatigue\", \"static_activation\" or \"endurance\", got "
             "enum value %d",
             (int)o->kind);
    if (o->exponent != 2 && o->exponent != 3)
        fail(&v, MYO_E_INVALID, "/objective/exponent", "must be 2 or 3, got %d", o->exponent);
    check_range(&v, "/objective/regularization", o->regularization, 0.0, 1.0, CLOSED,
                MYO_E_INVALID);

    /* horizon */
    bool horizon_ok = false;
    if (p->horizon_s == 0.0)
        fail(&v, MYO_E_INVALID, "/horizon_s",
             "is required: the duration of the hold in s, in (0, %s]; got 0",
             num(bh, lim.max_horizon_s));
    else
        horizon_ok = check_range(&v, "/horizon_s", p->horizon_s, MYO_HORIZON_MIN_S,
                                 lim.max_horizon_s, CLOSED, MYO_E_LIMIT);

    /* discretization */
    const struct myo_discretization *d = &p->discretization;
    bool intervals_ok =
        check_int(&v, "/discretization/intervals", d->intervals, 2, lim.max_intervals, MYO_E_LIMIT);
    if (horizon_ok && intervals_ok && !(p->horizon_s / d->intervals >= MYO_INTERVAL_MIN_S)) {
        /* shorter intervals than the solver resolves (issue #18: a horizon of 4.9e-324 s
         * made breaks that do not increase) */
        char bi[32];
        intervals_ok = false;
        fail(&v, MYO_E_INVALID, "/discretization/intervals",
             "makes intervals of horizon_s / intervals = %s s, shorter than %s s: at most %.0f "
             "intervals for a horizon of %s s",
             num(bx, p->horizon_s / d->intervals), num(bi, MYO_INTERVAL_MIN_S),
             floor(p->horizon_s / MYO_INTERVAL_MIN_S), num(bh, p->horizon_s));
    }
    if (d->method == MYO_METHOD_FOURIER) {
        bool order_ok = check_int(&v, "/discretization/order", d->order, 1, MYO_FOURIER_ORDER_MAX,
                                  MYO_E_INVALID);
        if (order_ok && intervals_ok && 2 * d->order + 1 > d->intervals) {
            order_ok = false;
            fail(&v, MYO_E_INVALID, "/discretization/order",
                 "2 order + 1 coefficients need at least as many intervals: order %d needs "
                 "intervals >= %d, got %d",
                 d->order, 2 * d->order + 1, d->intervals);
        }
        if (!isfinite(d->omega0_rad_s) || d->omega0_rad_s < 0.0) {
            fail(&v, MYO_E_INVALID, "/discretization/omega0_rad_s",
                 "must be a finite number >= 0 (0 means pi / horizon_s), got %s",
                 num(bx, d->omega0_rad_s));
        } else if (d->omega0_rad_s > 0.0 && order_ok && intervals_ok && horizon_ok) {
            /* the highest harmonic sampled at least twice a period by the grid (Nyquist); the
             * product cannot overflow to a false pass: an infinite one fails the test */
            double w = (double)d->order * d->omega0_rad_s * (p->horizon_s / d->intervals);
            if (!(w <= M_PI))
                fail(&v, MYO_E_INVALID, "/discretization/omega0_rad_s",
                     "is too high for the grid: order x omega0_rad_s x horizon_s / intervals "
                     "must be at most pi (two samples a period of the highest harmonic), "
                     "got %s",
                     num(bx, w));
        }
    } else if (d->method != MYO_METHOD_COLLOCATION) {
        fail(&v, MYO_E_INVALID, "/discretization/method",
             "must be \"collocation\" or \"fourier\", got enum value %d", (int)d->method);
    }

    /* the task profile */
    if (p->profile.n_phases > 0)
        validate_profile(&v, p, &lim, horizon_ok, intervals_ok);
    else if (p->profile.n_phases < 0)
        fail(&v, MYO_E_INVALID, "/load/profile/phases", "must list at least one phase");

    /* initial state */
    const struct myo_initial_state *s = &p->initial_state;
    if (s->kind == MYO_INITIAL_GIVEN)
        validate_given(&v, p, n);
    if (s->kind == MYO_INITIAL_REST || s->kind == MYO_INITIAL_GIVEN) {
        if (horizon_ok)
            check_range(&v, "/initial_state/ramp_s", s->ramp_s, MYO_INTERVAL_MIN_S, p->horizon_s,
                        OPEN_HI, MYO_E_INVALID);
        else if (!isfinite(s->ramp_s) || s->ramp_s <= 0.0)
            fail(&v, MYO_E_INVALID, "/initial_state/ramp_s", "must be a number > 0, got %s",
                 num(bx, s->ramp_s));
    } else if (s->kind != MYO_INITIAL_HOLDING) {
        fail(&v, MYO_E_INVALID, "/initial_state/kind",
             "must be \"holding\", \"rest\" or \"given\", got enum value %d", (int)s->kind);
    }

    /* output */
    double si = p->output.sample_interval_s;
    if (!isfinite(si) || si < 0.0) {
        fail(&v, MYO_E_INVALID, "/output/sample_interval_s",
             "must be a finite number >= 0 (0 means one sample per grid node), got %s",
             num(bx, si));
    } else if (horizon_ok && intervals_ok) {
        double count = sample_count(p);
        double values = count * (n > 0 ? n : 1);
        bool values_ok = true;
        if (lim.max_output_values > 0 && count <= (double)lim.max_output_samples &&
            values > (double)lim.max_output_values) {
            values_ok = false;
            /* the size of the result: issue #18 (3 muscles, 100001 samples: 37 MiB) */
            fail(&v, MYO_E_LIMIT, "/output/sample_interval_s",
                 "gives %s samples of %d muscles, %s values: more than the limit of %ld "
                 "(a configured limit; a larger sample_interval_s returns fewer)",
                 num(bx, count), n, num(bh, values), lim.max_output_values);
        }
        double rate = p->output.stimulation_rate_hz;
        if (n_channels > 0 && values_ok && count <= (double)lim.max_output_samples &&
            isfinite(rate) && rate > 0.0 && rate <= MYO_STIM_RATE_MAX_HZ) {
            /* the schedules are part of the result's size: one value per channel and update */
            double sc = floor(p->horizon_s * rate * (1.0 + 1e-9)) + 1.0;
            double sv = sc * n_channels;
            char bs[32], br[32];
            if (sc > (double)lim.max_output_samples)
                fail(&v, MYO_E_LIMIT, "/output/stimulation_rate_hz",
                     "gives %s updates over the horizon, more than the limit of %d samples "
                     "(a configured limit; a lower rate returns fewer)",
                     num(bs, sc), lim.max_output_samples);
            else if (lim.max_output_values > 0 && values + sv > (double)lim.max_output_values)
                fail(&v, MYO_E_LIMIT, "/output/stimulation_rate_hz",
                     "gives %s updates of %d channels, %s values, beside %s of the samples: "
                     "more than the limit of %ld (a configured limit; a lower rate returns "
                     "fewer)",
                     num(bs, sc), n_channels, num(br, sv), num(bh, values), lim.max_output_values);
        }
        if (count > (double)lim.max_output_samples) {
            if (si == 0.0)
                fail(&v, MYO_E_LIMIT, "/output/sample_interval_s",
                     "0 returns one sample per grid node: %d samples exceed the limit of %d",
                     d->intervals + 1, lim.max_output_samples);
            else
                fail(&v, MYO_E_LIMIT, "/output/sample_interval_s",
                     "gives %s samples over the horizon, more than the limit of %d", num(bx, count),
                     lim.max_output_samples);
        }
    }

    check_range(&v, "/output/stimulation_rate_hz", p->output.stimulation_rate_hz, 0.0,
                MYO_STIM_RATE_MAX_HZ, OPEN_LO, MYO_E_INVALID);

    /* solver */
    check_range(&v, "/solver/tolerance", p->solver.tolerance, 1e-12, 1e-2, CLOSED, MYO_E_INVALID);
    check_int(&v, "/solver/max_iterations", p->solver.max_iterations, 1, 100000, MYO_E_INVALID);
    check_range(&v, "/solver/time_limit_s", p->solver.time_limit_s, 0.0, lim.max_time_limit_s,
                OPEN_LO, MYO_E_LIMIT);
    check_range(&v, "/solver/moment_band", p->solver.moment_band, MYO_MOMENT_BAND_MIN,
                MYO_MOMENT_BAND_MAX, CLOSED, MYO_E_INVALID);

    if (p->solver.linear_solver != MYO_LINEAR_AUTO &&
        p->solver.linear_solver != MYO_LINEAR_FRONTAL &&
        p->solver.linear_solver != MYO_LINEAR_MUMPS)
        fail(&v, MYO_E_INVALID, "/solver/linear_solver", "unknown linear solver");

    /* combinations */
    if (p->solver.linear_solver == MYO_LINEAR_FRONTAL && d->method != MYO_METHOD_COLLOCATION)
        fail(&v, MYO_E_UNSUPPORTED, "/solver/linear_solver",
             "the frontal factorization is for the collocation's chain-structured systems; the "
             "fourier series couples every node (use \"auto\" or \"mumps\")");
    if (s->kind == MYO_INITIAL_GIVEN && d->method == MYO_METHOD_FOURIER)
        fail(&v, MYO_E_UNSUPPORTED, "/initial_state/kind",
             "method \"fourier\" starts holding or from rest (its node states are linear in the "
             "coefficients); a given initial state needs method \"collocation\"");
    if (o->kind == MYO_OBJECTIVE_ENDURANCE && d->method != MYO_METHOD_COLLOCATION)
        fail(&v, MYO_E_UNSUPPORTED, "/discretization/method",
             "objective \"endurance\" has a free final time, transcribed by collocation only: use "
             "method \"collocation\"");
    if (o->kind == MYO_OBJECTIVE_STATIC && d->method != MYO_METHOD_COLLOCATION)
        fail(&v, MYO_E_UNSUPPORTED, "/discretization/method",
             "objective \"static_activation\" is solved instant by instant on the collocation "
             "grid: use method \"collocation\"");
    if (d->method == MYO_METHOD_FOURIER) {
        for (int i = 0; i < n; i++) {
            const struct myo_fatigue_params *f = &p->muscles[i].fatigue;
            if (f->ld != f->lr) {
                char ptr[MYO_ERROR_POINTER_MAX];
                snprintf(ptr, sizeof ptr, "/muscles/%d/fatigue/lr", i);
                fail(&v, MYO_E_UNSUPPORTED, ptr,
                     "method \"fourier\" uses the smooth drive C = L (min(u, 1 - Mf) - Ma), "
                     "which needs ld = lr; use \"collocation\"");
            }
        }
    }
    return v.first;
}
