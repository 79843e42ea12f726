/* src/verify/simulate.c — Dormand-Prince 5(4) with switch location on the exact fatigue model.
 *
 * DESIGN: see simulate.h. One call owns one workspace (two mallocs, freed before return) and
 * walks the segments in order; inside a segment it takes adaptive steps with every muscle's
 * branch of eq. (7) frozen, watches the switching functions on the dense output of each accepted
 * step, and cuts the step at the earliest located switch. It never calls u outside the segment
 * it is in, never steps across a break, and keeps no pointer to caller memory after returning.
 */
#include "simulate.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model/model.h"

/* Dormand & Prince 1980, RK5(4)7M (FSAL); error weights and dense output (contd5) as in Hairer,
 * Norsett & Wanner, Solving Ordinary Differential Equations I, sec. II.5/II.6, and dopri5.f. */
static const double C2 = 1.0 / 5.0, C3 = 3.0 / 10.0, C4 = 4.0 / 5.0, C5 = 8.0 / 9.0;
static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                    A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                    A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
static const double B1 = 35.0 / 384.0, B3 = 500.0 / 1113.0, B4 = 125.0 / 192.0,
                    B5 = -2187.0 / 6784.0, B6 = 11.0 / 84.0;
static const double E1 = 71.0 / 57600.0, E3 = -71.0 / 16695.0, E4 = 71.0 / 1920.0,
                    E5 = -17253.0 / 339200.0, E6 = 22.0 / 525.0, E7 = -1.0 / 40.0;
static const double D1 = -12715105075.0 / 11282082432.0, D3 = 87487479700.0 / 32700410799.0,
                    D4 = -10690763975.0 / 1880347072.0, D5 = 701980252875.0 / 199316789632.0,
                    D6 = -1453857185.0 / 822651844.0, D7 = 69997945.0 / 29380423.0;

/* PI step-size control of dopri5.f: beta 0.04, safety 0.9, factor in [0.2, 10]. */
static const double CTRL_BETA = 0.04, CTRL_EXPO = 0.2 - 0.04 * 0.75, CTRL_SAFE = 0.9;
static const double CTRL_FACMIN = 0.2, CTRL_FACMAX = 10.0;

/* Where the switching functions are sampled in a step: the stage abscissae (whose u is known)
 * plus one extra point in the wide gap between c3 and c4. */
#define N_SAMPLES 7
static const double SAMPLE_THETA[N_SAMPLES] = {0.0,       1.0 / 5.0, 3.0 / 10.0, 0.55,
                                               4.0 / 5.0, 8.0 / 9.0, 1.0};
#define SAMPLE_EXTRA 3

struct sim {
    const struct myo_muscle *muscles;
    int n;
    size_t dim;
    myo_sim_excitation_fn ufn;
    void *user;
    int seg;
    struct myo_sim_settings set;
    struct myo_sim_stats st;
    struct myo_error *err;
    double *y;      /* state at t */
    double *y1;     /* state at the end of the current step */
    double *ys;     /* stage state */
    double *k[7];   /* stage derivatives; k[0] = f(t, y) */
    double *rc[5];  /* dense output coefficients of the current step */
    double *ust[7]; /* u at the stages; ust[0] = u(t) */
    double *uext;   /* u at the extra sample point */
    double *uw;     /* u scratch for root finding */
    double *troot;  /* per muscle: theta of its earliest switch in the step */
    int *reg;       /* per muscle: frozen branch of eq. (7) */
    int *rto;       /* per muscle: branch after its switch */
};

static enum myo_status eval_u(struct sim *s, double t, double *u)
{
    s->st.u_evals++;
    int rc = s->ufn(s->seg, t, u, s->user);
    if (rc != 0)
        return myo_error_set(s->err, MYO_E_INVALID, "",
                             "excitation callback returned %d in segment %d at t = %.17g", rc,
                             s->seg, t);
    for (int i = 0; i < s->n; i++) {
        if (!isfinite(u[i]))
            return myo_error_set(s->err, MYO_E_NUMERIC, "",
                                 "excitation u[%d] is not finite in segment %d at t = %.17g", i,
                                 s->seg, t);
    }
    return MYO_OK;
}

/* The drive C in a given branch of paper eq. (7) (Xia & Frey-Law 2008). */
static double drive(const struct myo_fatigue_params *p, int regime, double u, double ma, double mr)
{
    switch (regime) {
    case 0:
        return p->lr * (u - ma); /* eq. (7), u < Ma: relax toward the demand */
    case 1:
        return p->ld * (u - ma); /* eq. (7), Ma <= u < Ma + Mr: recruit toward the demand */
    default:
        return p->ld * mr; /* eq. (7), u >= Ma + Mr: recruit all rested fibres */
    }
}

/* Paper eqs. (4)-(6) with every muscle in its frozen branch. */
static void deriv(struct sim *s, const double *u, const double *y, double *dy)
{
    s->st.rhs_evals++;
    for (int i = 0; i < s->n; i++) {
        const struct myo_fatigue_params *p = &s->muscles[i].fatigue;
        const double ma = y[3 * i], mr = y[3 * i + 1], mf = y[3 * i + 2];
        const double c = drive(p, s->reg[i], u[i], ma, mr);
        dy[3 * i] = c - p->kf * ma;              /* eq. (4) */
        dy[3 * i + 1] = -c + p->kr * mf;         /* eq. (5) */
        dy[3 * i + 2] = p->kf * ma - p->kr * mf; /* eq. (6) */
    }
}

/* One Dormand-Prince step from (t, y) with k[0] = f(t, y) to t1 = t + h (t1 exact, so that a
 * step ending on a break evaluates u exactly there). Fills y1, k[1..6], ust[1..6] and the
 * weighted RMS norm of the local error estimate. */
static enum myo_status dp_step(struct sim *s, double t, double h, double t1, double *errn)
{
    const size_t d = s->dim;
    const double *y = s->y;
    double *ys = s->ys, *y1 = s->y1;
    double *const *k = s->k;
    enum myo_status rc;

    for (size_t j = 0; j < d; j++)
        ys[j] = y[j] + h * A21 * k[0][j];
    rc = eval_u(s, fmin(t + C2 * h, t1), s->ust[1]);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->ust[1], ys, k[1]);

    for (size_t j = 0; j < d; j++)
        ys[j] = y[j] + h * (A31 * k[0][j] + A32 * k[1][j]);
    rc = eval_u(s, fmin(t + C3 * h, t1), s->ust[2]);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->ust[2], ys, k[2]);

    for (size_t j = 0; j < d; j++)
        ys[j] = y[j] + h * (A41 * k[0][j] + A42 * k[1][j] + A43 * k[2][j]);
    rc = eval_u(s, fmin(t + C4 * h, t1), s->ust[3]);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->ust[3], ys, k[3]);

    for (size_t j = 0; j < d; j++)
        ys[j] = y[j] + h * (A51 * k[0][j] + A52 * k[1][j] + A53 * k[2][j] + A54 * k[3][j]);
    rc = eval_u(s, fmin(t + C5 * h, t1), s->ust[4]);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->ust[4], ys, k[4]);

    for (size_t j = 0; j < d; j++)
        ys[j] = y[j] +
                h * (A61 * k[0][j] + A62 * k[1][j] + A63 * k[2][j] + A64 * k[3][j] + A65 * k[4][j]);
    rc = eval_u(s, t1, s->ust[5]);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->ust[5], ys, k[5]);

    for (size_t j = 0; j < d; j++)
        y1[j] =
            y[j] + h * (B1 * k[0][j] + B3 * k[2][j] + B4 * k[3][j] + B5 * k[4][j] + B6 * k[5][j]);
    /* stages 6 and 7 share the time t1, hence u */
    memcpy(s->ust[6], s->ust[5], (size_t)s->n * sizeof(double));
    deriv(s, s->ust[6], y1, k[6]);

    double sum = 0.0;
    for (size_t j = 0; j < d; j++) {
        double e = h * (E1 * k[0][j] + E3 * k[2][j] + E4 * k[3][j] + E5 * k[4][j] + E6 * k[5][j] +
                        E7 * k[6][j]);
        double sk = s->set.atol + s->set.rtol * fmax(fabs(y[j]), fabs(y1[j]));
        sum += (e / sk) * (e / sk);
    }
    *errn = sqrt(sum / (double)d);
    return MYO_OK;
}

static void dense_prepare(struct sim *s, double h)
{
    double *const *k = s->k;
    for (size_t j = 0; j < s->dim; j++) {
        double ydiff = s->y1[j] - s->y[j];
        double bspl = h * k[0][j] - ydiff;
        s->rc[0][j] = s->y[j];
        s->rc[1][j] = ydiff;
        s->rc[2][j] = bspl;
        s->rc[3][j] = ydiff - h * k[6][j] - bspl;
        s->rc[4][j] = h * (D1 * k[0][j] + D3 * k[2][j] + D4 * k[3][j] + D5 * k[4][j] +
                           D6 * k[5][j] + D7 * k[6][j]);
    }
}

static double dense(const struct sim *s, size_t j, double theta)
{
    if (theta <= 0.0)
        return s->y[j];
    if (theta >= 1.0)
        return s->y1[j];
    double th1 = 1.0 - theta;
    return s->rc[0][j] +
           theta * (s->rc[1][j] + th1 * (s->rc[2][j] + theta * (s->rc[3][j] + th1 * s->rc[4][j])));
}

/* The switching functions watched in a branch, written phi = sign * g so that phi >= 0 while the
 * branch is right; crossing phi = 0 leads to branch `to`. g1 = u - Ma, g2 = u - Ma - Mr. */
struct watch {
    int g; /* 1 or 2 */
    double sign;
    int to;
};

static int watches(int regime, struct watch w[2])
{
    switch (regime) {
    case 0:
        w[0] = (struct watch){1, -1.0, 1};
        return 1;
    case 1:
        w[0] = (struct watch){1, 1.0, 0};
        w[1] = (struct watch){2, -1.0, 2};
        return 2;
    default:
        w[0] = (struct watch){2, 1.0, 1};
        return 1;
    }
}

static double phi_of(const struct watch *w, double u, double ma, double mr)
{
    double g = w->g == 1 ? u - ma : u - ma - mr;
    return w->sign * g;
}

/* Hysteresis band of the switch detection for one muscle: event_band local error tolerances of
 * a quantity of the size of u and Ma + Mr (the state, hence g, is only known to about that). */
static double band(const struct sim *s, double u, double ma, double mr)
{
    return s->set.event_band * (s->set.atol + s->set.rtol * fmax(fabs(u), fabs(ma) + fabs(mr)));
}

static double phi_at(const struct sim *s, int i, const struct watch *w, double theta,
                     const double *u)
{
    return phi_of(w, u[i], dense(s, (size_t)(3 * i), theta), dense(s, (size_t)(3 * i + 1), theta));
}

/* Illinois (modified regula falsi) on [a, b] with phi(a) = fa >= 0 > fb = phi(b); returns the
 * b end of the final bracket, i.e. the earliest time known to be past the switch. */
static enum myo_status locate(struct sim *s, int i, const struct watch *w, double t, double h,
                              double a, double fa, double b, double fb, double ttol, double *root)
{
    int side = 0;
    for (int it = 0; it < 200 && (b - a) * h > ttol; it++) {
        double c = b - fb * (b - a) / (fb - fa);
        if (!(c > a && c < b))
            c = 0.5 * (a + b);
        if (c <= a || c >= b)
            break; /* bracket at rounding resolution */
        enum myo_status rc = eval_u(s, t + c * h, s->uw);
        if (rc != MYO_OK)
            return rc;
        double fc = phi_at(s, i, w, c, s->uw);
        if (fc < 0.0) {
            b = c;
            fb = fc;
            if (side == -1)
                fa *= 0.5;
            side = -1;
        } else {
            a = c;
            fa = fc;
            if (side == 1)
                fb *= 0.5;
            side = 1;
        }
    }
    *root = b;
    return MYO_OK;
}

/* Looks for branch switches in the accepted step [t, t + h]. *theta_min is 2 when there is
 * none; otherwise troot[i] (2 for none) and rto[i] say which muscles switch where. */
static enum myo_status find_switches(struct sim *s, double t, double h, double ttol,
                                     double *theta_min)
{
    const double *us[N_SAMPLES] = {s->ust[0], s->ust[1], s->ust[2], s->uext,
                                   s->ust[3], s->ust[4], s->ust[6]};
    enum myo_status rc = eval_u(s, t + SAMPLE_THETA[SAMPLE_EXTRA] * h, s->uext);
    if (rc != MYO_OK)
        return rc;
    *theta_min = 2.0;
    for (int i = 0; i < s->n; i++) {
        struct watch w[2];
        int nw = watches(s->reg[i], w);
        const double tol = band(s, s->ust[0][i], s->y[3 * i], s->y[3 * i + 1]);
        s->troot[i] = 2.0;
        for (int q = 0; q < nw; q++) {
            double ph[N_SAMPLES];
            int jb = -1;
            for (int j = 0; j < N_SAMPLES && jb < 0; j++) {
                ph[j] = phi_at(s, i, &w[q], SAMPLE_THETA[j], us[j]);
                if (ph[j] < -tol)
                    jb = j;
            }
            if (jb <= 0) {
                /* jb == 0: the branch was already wrong at t by more than the hysteresis, which
                 * only a bad classification could cause; switch at t. */
                if (jb == 0 && 0.0 < s->troot[i]) {
                    s->troot[i] = 0.0;
                    s->rto[i] = w[q].to;
                }
                continue;
            }
            int ja = jb - 1;
            while (ja >= 0 && ph[ja] < 0.0)
                ja--;
            double root = 0.0;
            if (ja >= 0) {
                rc = locate(s, i, &w[q], t, h, SAMPLE_THETA[ja], ph[ja], SAMPLE_THETA[jb], ph[jb],
                            ttol, &root);
                if (rc != MYO_OK)
                    return rc;
            }
            if (root < s->troot[i]) {
                s->troot[i] = root;
                s->rto[i] = w[q].to;
            }
        }
        if (s->troot[i] < *theta_min)
            *theta_min = s->troot[i];
    }
    return MYO_OK;
}

/* Keeps in troot only the muscles whose switch lies within ttol of the earliest one (0 for
 * those, 2 for the others), before a cut changes the step size. */
static void mark_switches(struct sim *s, double theta_min, double h, double ttol)
{
    for (int i = 0; i < s->n; i++)
        s->troot[i] = (s->troot[i] <= 1.0 && (s->troot[i] - theta_min) * h <= ttol) ? 0.0 : 2.0;
}

/* Switches the marked muscles at time t, state y and excitation ust[0]; then k[0] is
 * recomputed in the new branches (C is continuous, but only up to L |g|). */
static void apply_switches(struct sim *s, double t)
{
    for (int i = 0; i < s->n; i++) {
        if (s->troot[i] > 1.0)
            continue;
        int from = s->reg[i], to = s->rto[i];
        double u = s->ust[0][i], ma = s->y[3 * i], mr = s->y[3 * i + 1];
        const double tol = band(s, u, ma, mr);
        /* Mr = 0 makes both surfaces meet: go on to the far branch when it is plainly right */
        if (to == 1 && from == 0 && u - ma - mr > tol)
            to = 2;
        else if (to == 1 && from == 2 && u - ma < -tol)
            to = 0;
        s->reg[i] = to;
        if (s->st.switches_logged < MYO_SIM_SWITCH_LOG_MAX) {
            struct myo_sim_switch *sw = &s->st.switches[s->st.switches_logged++];
            sw->t = t;
            sw->muscle = i;
            sw->from = from;
            sw->to = to;
        }
        s->st.regime_switches++;
    }
    deriv(s, s->ust[0], s->y, s->k[0]);
}

/* Initial step of a segment, Hairer's HINIT (dopri5.f) with RMS norms, capped by hcap. Uses k[1]
 * and ys as scratch. */
static enum myo_status initial_step(struct sim *s, double t, double hcap, double *h_out)
{
    const size_t d = s->dim;
    double dnf = 0.0, dny = 0.0;
    for (size_t j = 0; j < d; j++) {
        double sk = s->set.atol + s->set.rtol * fabs(s->y[j]);
        dnf += (s->k[0][j] / sk) * (s->k[0][j] / sk);
        dny += (s->y[j] / sk) * (s->y[j] / sk);
    }
    dnf /= (double)d;
    dny /= (double)d;
    double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : 0.01 * sqrt(dny / dnf);
    h = fmin(h, hcap);
    for (size_t j = 0; j < d; j++)
        s->ys[j] = s->y[j] + h * s->k[0][j];
    enum myo_status rc = eval_u(s, t + h, s->uw);
    if (rc != MYO_OK)
        return rc;
    deriv(s, s->uw, s->ys, s->k[1]);
    double der2 = 0.0;
    for (size_t j = 0; j < d; j++) {
        double sk = s->set.atol + s->set.rtol * fabs(s->y[j]);
        double q = (s->k[1][j] - s->k[0][j]) / sk;
        der2 += q * q;
    }
    der2 = sqrt(der2 / (double)d) / h;
    double der12 = fmax(der2, sqrt(dnf));
    double h1 = der12 <= 1e-15 ? fmax(1e-6, h * 1e-3) : pow(0.01 / der12, 0.2);
    *h_out = fmin(fmin(100.0 * h, h1), hcap);
    return MYO_OK;
}

/* Partition check of one state; MYO_E_NUMERIC when it is not finite. */
static enum myo_status check_state(struct sim *s, const double *x, double t)
{
    for (int i = 0; i < s->n; i++) {
        double sum = x[3 * i] + x[3 * i + 1] + x[3 * i + 2];
        if (!isfinite(sum))
            return myo_error_set(s->err, MYO_E_NUMERIC, "",
                                 "state of muscle %d is not finite at t = %.17g", i, t);
        double e = fabs(sum - 1.0);
        if (e > s->st.max_partition_error)
            s->st.max_partition_error = e;
    }
    return MYO_OK;
}

/* Writes the outputs in (t, t1] from the dense output of the step just taken. */
static enum myo_status emit(struct sim *s, double t, double t1, const double *out_t, int n_out,
                            int *jo, double *out_x)
{
    while (*jo < n_out && out_t[*jo] <= t1) {
        double *row = out_x + (size_t)*jo * s->dim;
        double to = out_t[*jo];
        if (to >= t1) {
            memcpy(row, s->y1, s->dim * sizeof(double));
        } else {
            double theta = (to - t) / (t1 - t);
            for (size_t j = 0; j < s->dim; j++)
                row[j] = dense(s, j, theta);
        }
        enum myo_status rc = check_state(s, row, to);
        if (rc != MYO_OK)
            return rc;
        (*jo)++;
    }
    return MYO_OK;
}

void myo_sim_settings_default(struct myo_sim_settings *settings)
{
    settings->rtol = 1e-9;
    settings->atol = 1e-11;
    settings->h_max = 0.0;
    settings->max_steps = 10000000;
    settings->event_band = 4.0;
}

enum myo_status myo_sim_settings_validate(const struct myo_sim_settings *s, struct myo_error *err)
{
    if (!(s->rtol >= 1e-14 && s->rtol < 1.0))
        return myo_error_set(err, MYO_E_INVALID, "", "settings.rtol must be in [1e-14, 1)");
    if (!(s->atol > 0.0 && isfinite(s->atol)))
        return myo_error_set(err, MYO_E_INVALID, "", "settings.atol must be finite and > 0");
    if (!(s->h_max >= 0.0 && isfinite(s->h_max)))
        return myo_error_set(err, MYO_E_INVALID, "", "settings.h_max must be finite and >= 0");
    if (s->max_steps <= 0)
        return myo_error_set(err, MYO_E_INVALID, "", "settings.max_steps must be > 0");
    if (!(s->event_band >= 0.0 && s->event_band <= 1e3))
        return myo_error_set(err, MYO_E_INVALID, "", "settings.event_band must be in [0, 1000]");
    return MYO_OK;
}

static enum myo_status validate_args(const struct myo_muscle *muscles, int n, const double *breaks,
                                     int n_segments, myo_sim_excitation_fn u, const double *x0,
                                     const double *out_t, int n_out, double *out_x,
                                     struct myo_error *err)
{
    if (muscles == NULL || n <= 0)
        return myo_error_set(err, MYO_E_INVALID, "", "need at least one muscle");
    if (n > (1 << 24))
        return myo_error_set(err, MYO_E_INVALID, "", "too many muscles (%d)", n);
    for (int i = 0; i < n; i++) {
        const struct myo_fatigue_params *p = &muscles[i].fatigue;
        const char *bad = NULL;
        if (!(p->kf >= 0.0 && isfinite(p->kf)))
            bad = "kf";
        else if (!(p->kr >= 0.0 && isfinite(p->kr)))
            bad = "kr";
        else if (!(p->ld > 0.0 && isfinite(p->ld)))
            bad = "ld";
        else if (!(p->lr > 0.0 && isfinite(p->lr)))
            bad = "lr";
        if (bad != NULL) {
            char ptr[MYO_ERROR_POINTER_MAX];
            snprintf(ptr, sizeof ptr, "/muscles/%d/fatigue/%s", i, bad);
            return myo_error_set(err, MYO_E_INVALID, ptr,
                                 "fatigue rate %s of muscle %d must be finite and %s", bad, i,
                                 bad[0] == 'k' ? ">= 0" : "> 0");
        }
    }
    if (breaks == NULL || n_segments <= 0)
        return myo_error_set(err, MYO_E_INVALID, "", "need at least one segment");
    for (int k = 0; k <= n_segments; k++) {
        if (!isfinite(breaks[k]))
            return myo_error_set(err, MYO_E_INVALID, "", "breaks[%d] is not finite", k);
        if (k > 0 && !(breaks[k] > breaks[k - 1]))
            return myo_error_set(err, MYO_E_INVALID, "",
                                 "breaks must increase strictly (breaks[%d] <= breaks[%d])", k,
                                 k - 1);
    }
    if (u == NULL)
        return myo_error_set(err, MYO_E_INVALID, "", "no excitation callback");
    if (x0 == NULL)
        return myo_error_set(err, MYO_E_INVALID, "", "no initial state");
    for (int i = 0; i < n; i++) {
        for (int c = 0; c < 3; c++) {
            double v = x0[3 * i + c];
            if (!(v >= -1e-6 && v <= 1.0 + 1e-6))
                return myo_error_set(err, MYO_E_INVALID, "",
                                     "x0[%d] (muscle %d) must be finite and in [0, 1]", 3 * i + c,
                                     i);
        }
        double sum = x0[3 * i] + x0[3 * i + 1] + x0[3 * i + 2];
        if (!(fabs(sum - 1.0) <= 1e-6))
            return myo_error_set(err, MYO_E_INVALID, "",
                                 "Ma + Mr + Mf of muscle %d is %.17g, not 1", i, sum);
    }
    if (n_out < 0)
        return myo_error_set(err, MYO_E_INVALID, "", "n_out must be >= 0");
    if (n_out > 0 && (out_t == NULL || out_x == NULL))
        return myo_error_set(err, MYO_E_INVALID, "", "out_t and out_x are required");
    for (int j = 0; j < n_out; j++) {
        if (!(out_t[j] >= breaks[0] && out_t[j] <= breaks[n_segments]))
            return myo_error_set(err, MYO_E_INVALID, "",
                                 "out_t[%d] = %.17g is outside [%.17g, %.17g]", j, out_t[j],
                                 breaks[0], breaks[n_segments]);
        if (j > 0 && out_t[j] < out_t[j - 1])
            return myo_error_set(err, MYO_E_INVALID, "", "out_t is not sorted at %d", j);
    }
    return MYO_OK;
}

/* Branch of a muscle at a segment start: the previous one while it is right within the
 * hysteresis (u continuous across the break keeps a sliding muscle where it is), otherwise
 * eq. (7)'s own rule. */
static int start_regime(const struct sim *s, int i, int prev, int have_prev)
{
    double u = s->ust[0][i], ma = s->y[3 * i], mr = s->y[3 * i + 1];
    if (have_prev) {
        struct watch w[2];
        int nw = watches(prev, w), ok = 1;
        for (int q = 0; q < nw; q++)
            ok = ok && phi_of(&w[q], u, ma, mr) >= -band(s, u, ma, mr);
        if (ok)
            return prev;
    }
    return myo_model_drive_regime(u, ma, mr);
}

static enum myo_status run(struct sim *s, const double *breaks, int n_segments, const double *out_t,
                           int n_out, double *out_x)
{
    enum myo_status rc;
    double t = breaks[0];
    int jo = 0;
    while (jo < n_out && out_t[jo] <= t) {
        memcpy(out_x + (size_t)jo * s->dim, s->y, s->dim * sizeof(double));
        rc = check_state(s, s->y, t);
        if (rc != MYO_OK)
            return rc;
        jo++;
    }
    double facold = 1e-4;
    for (int kseg = 0; kseg < n_segments; kseg++) {
        const double tb = breaks[kseg + 1];
        s->seg = kseg;
        t = breaks[kseg];
        rc = eval_u(s, t, s->ust[0]);
        if (rc != MYO_OK)
            return rc;
        for (int i = 0; i < s->n; i++)
            s->reg[i] = start_regime(s, i, s->reg[i], kseg > 0);
        deriv(s, s->ust[0], s->y, s->k[0]);
        double hcap = tb - t;
        if (s->set.h_max > 0.0 && s->set.h_max < hcap)
            hcap = s->set.h_max;
        double h;
        rc = initial_step(s, t, hcap, &h);
        if (rc != MYO_OK)
            return rc;
        int last_rejected = 0, zero_events = 0;
        while (t < tb) {
            if (s->st.steps + s->st.rejected >= s->set.max_steps)
                return myo_error_set(s->err, MYO_E_NUMERIC, "",
                                     "max_steps (%ld) reached at t = %.17g", s->set.max_steps, t);
            double hh = h;
            if (s->set.h_max > 0.0 && hh > s->set.h_max)
                hh = s->set.h_max;
            double t1;
            if (tb - t <= 1.01 * hh && (s->set.h_max == 0.0 || tb - t <= s->set.h_max))
                t1 = tb; /* land on the break exactly, without leaving a sliver */
            else
                t1 = t + hh;
            hh = t1 - t;
            double errn;
            rc = dp_step(s, t, hh, t1, &errn);
            if (rc != MYO_OK)
                return rc;
            if (!(errn <= 1.0)) {
                s->st.rejected++;
                double fac11 = isfinite(errn) ? pow(errn, CTRL_EXPO) : 1e3;
                h = hh / fmin(1.0 / CTRL_FACMIN, fac11 / CTRL_SAFE);
                last_rejected = 1;
                if (h < 16.0 * DBL_EPSILON * fmax(fabs(t), fabs(tb)))
                    return myo_error_set(s->err, MYO_E_NUMERIC, "",
                                         "step size underflow (h = %.3g) at t = %.17g", h, t);
                continue;
            }
            double fac = pow(errn, CTRL_EXPO) / pow(facold, CTRL_BETA);
            fac = fmax(1.0 / CTRL_FACMAX, fmin(1.0 / CTRL_FACMIN, fac / CTRL_SAFE));
            double hnew = hh / fac;
            if (last_rejected)
                hnew = fmin(hnew, hh);
            facold = fmax(errn, 1e-4);
            last_rejected = 0;

            dense_prepare(s, hh);
            const double ttol = 1e-13 * fmax(1.0, fabs(t1));
            double theta_min;
            rc = find_switches(s, t, hh, ttol, &theta_min);
            if (rc != MYO_OK)
                return rc;
            int event = theta_min <= 1.0;
            if (event) {
                double te = t + theta_min * hh;
                mark_switches(s, theta_min, hh, ttol);
                if (te - t <= ttol) {
                    /* switch at t without stepping; the hysteresis makes a way back need a
                     * real move, so a run of these means a surface the branches disagree on */
                    apply_switches(s, t);
                    if (++zero_events > 2 * s->n + 8)
                        return myo_error_set(s->err, MYO_E_NUMERIC, "",
                                             "branch switching does not settle at t = %.17g", t);
                    h = hh;
                    continue;
                }
                if (t1 - te > ttol) {
                    /* cut the step at the switch: recompute it up to te, so no step straddles
                     * a kink of eq. (7) and the state at te is the 5th-order one */
                    t1 = te;
                    hh = te - t;
                    rc = dp_step(s, t, hh, t1, &errn);
                    if (rc != MYO_OK)
                        return rc;
                    dense_prepare(s, hh);
                }
            }
            s->st.steps++;
            rc = emit(s, t, t1, out_t, n_out, &jo, out_x);
            if (rc != MYO_OK)
                return rc;
            rc = check_state(s, s->y1, t1);
            if (rc != MYO_OK)
                return rc;
            double *tmp = s->y;
            s->y = s->y1;
            s->y1 = tmp;
            tmp = s->k[0];
            s->k[0] = s->k[6];
            s->k[6] = tmp;
            memcpy(s->ust[0], s->ust[6], (size_t)s->n * sizeof(double));
            t = t1;
            zero_events = 0;
            if (event)
                apply_switches(s, t);
            h = hnew;
        }
    }
    return MYO_OK;
}

enum myo_status myo_simulate(const struct myo_muscle *muscles, int n, const double *breaks,
                             int n_segments, myo_sim_excitation_fn u, void *user, const double *x0,
                             const double *out_t, int n_out, double *out_x,
                             const struct myo_sim_settings *settings, struct myo_sim_stats *stats,
                             struct myo_error *err)
{
    struct sim s;
    memset(&s, 0, sizeof s);
    myo_error_clear(err);
    double *dbuf = NULL;
    int *ibuf = NULL;
    enum myo_status rc;

    if (settings != NULL)
        s.set = *settings;
    else
        myo_sim_settings_default(&s.set);
    rc = myo_sim_settings_validate(&s.set, err);
    if (rc != MYO_OK)
        goto done;
    rc = validate_args(muscles, n, breaks, n_segments, u, x0, out_t, n_out, out_x, err);
    if (rc != MYO_OK)
        goto done;

    s.muscles = muscles;
    s.n = n;
    s.dim = 3 * (size_t)n;
    s.ufn = u;
    s.user = user;
    s.err = err;
    /* y, y1, ys, k[7], rc[5]: 15 state vectors; ust[7], uext, uw, troot: 10 muscle vectors */
    dbuf = malloc((15 * s.dim + 10 * (size_t)n) * sizeof(double));
    ibuf = malloc(2 * (size_t)n * sizeof(int));
    if (dbuf == NULL || ibuf == NULL) {
        rc = myo_error_set(err, MYO_E_NOMEM, "", "simulation workspace for %d muscles", n);
        goto done;
    }
    double *p = dbuf;
    s.y = p, p += s.dim;
    s.y1 = p, p += s.dim;
    s.ys = p, p += s.dim;
    for (int q = 0; q < 7; q++)
        s.k[q] = p, p += s.dim;
    for (int q = 0; q < 5; q++)
        s.rc[q] = p, p += s.dim;
    for (int q = 0; q < 7; q++)
        s.ust[q] = p, p += n;
    s.uext = p, p += n;
    s.uw = p, p += n;
    s.troot = p;
    s.reg = ibuf;
    s.rto = ibuf + n;
    for (int i = 0; i < n; i++)
        s.reg[i] = 1;
    memcpy(s.y, x0, s.dim * sizeof(double));

    rc = run(&s, breaks, n_segments, out_t, n_out, out_x);

done:
    free(dbuf);
    free(ibuf);
    if (stats != NULL)
        *stats = s.st;
    return rc;
}
