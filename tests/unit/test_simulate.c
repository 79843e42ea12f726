/* tests/unit/test_simulate.c — the verification integrator against closed forms, invariants,
 * an independent fixed-step RK4, a trajectory sliding on a switching surface, bad arguments.
 *
 * Closed forms: in one branch of paper eq. (7) the model is linear, and with Ma + Mr + Mf = 1
 * eliminated it is a 2x2 system x' = A x + b, solved here by its eigen decomposition:
 *   relax/recruit (C = L (u - Ma), u constant), x = (Ma, Mf):
 *       A = [[-(L + kf), 0], [kf, -kr]], b = (L u, 0)
 *   saturated (C = Ld Mr, independent of u), x = (Mr, Mf):
 *       A = [[-Ld, kr], [-kf, -(kf + kr)]], b = (0, kf)
 */
#include <string.h>
#include <time.h>

#include "check.h"
#include "model/model.h"
#include "model/trajectory.h"
#include "verify/simulate.h"
#include "verify/verify.h"

/* ---- closed forms ---------------------------------------------------------------------- */

struct lin2 {
    double a[2][2], b[2];
};

/* x(t) of x' = A x + b from x(0) = x0; A with real distinct eigenvalues, det A != 0 */
static void lin2_solve(const struct lin2 *s, const double x0[2], double t, double x[2])
{
    const double(*a)[2] = s->a;
    double det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    double tr = a[0][0] + a[1][1];
    double xs[2] = {-(a[1][1] * s->b[0] - a[0][1] * s->b[1]) / det,
                    -(-a[1][0] * s->b[0] + a[0][0] * s->b[1]) / det};
    double sq = sqrt(tr * tr / 4.0 - det);
    double l1 = tr / 2.0 - sq; /* tr < 0: the large-magnitude one, no cancellation */
    double l2 = det / l1;
    double lam[2] = {l1, l2}, v[2][2];
    for (int q = 0; q < 2; q++) {
        double va[2] = {a[0][1], lam[q] - a[0][0]}, vb[2] = {lam[q] - a[1][1], a[1][0]};
        int use_a = hypot(va[0], va[1]) >= hypot(vb[0], vb[1]);
        v[q][0] = use_a ? va[0] : vb[0];
        v[q][1] = use_a ? va[1] : vb[1];
    }
    double z[2] = {x0[0] - xs[0], x0[1] - xs[1]};
    double dv = v[0][0] * v[1][1] - v[1][0] * v[0][1];
    double c1 = (z[0] * v[1][1] - v[1][0] * z[1]) / dv;
    double c2 = (v[0][0] * z[1] - z[0] * v[0][1]) / dv;
    double e1 = exp(l1 * t), e2 = exp(l2 * t);
    x[0] = xs[0] + c1 * v[0][0] * e1 + c2 * v[1][0] * e2;
    x[1] = xs[1] + c1 * v[0][1] * e1 + c2 * v[1][1] * e2;
}

static struct lin2 recruit_system(const struct myo_fatigue_params *p, double l, double u)
{
    struct lin2 s = {{{-(l + p->kf), 0.0}, {p->kf, -p->kr}}, {l * u, 0.0}};
    return s;
}

static struct lin2 saturated_system(const struct myo_fatigue_params *p)
{
    struct lin2 s = {{{-p->ld, p->kr}, {-p->kf, -(p->kf + p->kr)}}, {0.0, p->kf}};
    return s;
}

/* (Ma, Mr, Mf) at t in a recruit/relax branch with rate l, from (ma0, mf0) at t = 0 */
static void recruit_state(const struct myo_fatigue_params *p, double l, double u, double ma0,
                          double mf0, double t, double x[3])
{
    struct lin2 s = recruit_system(p, l, u);
    double z0[2] = {ma0, mf0}, z[2];
    lin2_solve(&s, z0, t, z);
    x[0] = z[0];
    x[1] = 1.0 - z[0] - z[1];
    x[2] = z[1];
}

/* (Ma, Mr, Mf) at t in the saturated branch, from (mr0, mf0) at t = 0 */
static void saturated_state(const struct myo_fatigue_params *p, double mr0, double mf0, double t,
                            double x[3])
{
    struct lin2 s = saturated_system(p);
    double z0[2] = {mr0, mf0}, z[2];
    lin2_solve(&s, z0, t, z);
    x[0] = 1.0 - z[0] - z[1];
    x[1] = z[0];
    x[2] = z[1];
}

static struct myo_muscle muscle(double kf, double kr, double ld, double lr)
{
    struct myo_muscle m;
    myo_muscle_default(&m);
    m.fatigue = (struct myo_fatigue_params){kf, kr, ld, lr};
    return m;
}

/* ---- excitations ------------------------------------------------------------------------- */

static int u_const(int segment, double t, double *u, void *user)
{
    (void)segment;
    (void)t;
    u[0] = *(const double *)user;
    return 0;
}

/* per segment k and muscle i: u = a + b sin(w (t - t_k) + ph) */
struct waves {
    int n;
    const double *breaks;
    double *a, *b, *w, *ph; /* [segment * n + i] */
    long calls;
    int bad_segment; /* set when u is asked for a time outside the segment */
};

static int u_waves(int segment, double t, double *u, void *user)
{
    struct waves *wv = user;
    wv->calls++;
    if (t < wv->breaks[segment] || t > wv->breaks[segment + 1])
        wv->bad_segment = 1;
    for (int i = 0; i < wv->n; i++) {
        int q = segment * wv->n + i;
        u[i] = wv->a[q] + wv->b[q] * sin(wv->w[q] * (t - wv->breaks[segment]) + wv->ph[q]);
    }
    return 0;
}

static unsigned long long rng_state = 0x9E3779B97F4A7C15ull;

static double rnd(void) /* xorshift64*, uniform in [0, 1) */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static void waves_random(struct waves *wv, int n, int n_seg, double *breaks, double seg_min,
                         double seg_max)
{
    wv->n = n;
    wv->breaks = breaks;
    wv->calls = 0;
    wv->bad_segment = 0;
    size_t m = (size_t)n * (size_t)n_seg;
    wv->a = malloc(4 * m * sizeof(double));
    wv->b = wv->a + m;
    wv->w = wv->b + m;
    wv->ph = wv->w + m;
    breaks[0] = 0.0;
    for (int k = 0; k < n_seg; k++) {
        breaks[k + 1] = breaks[k] + seg_min + (seg_max - seg_min) * rnd();
        for (int i = 0; i < n; i++) {
            size_t q = (size_t)k * n + i;
            wv->a[q] = 0.05 + 0.9 * rnd();
            wv->b[q] = fmin(wv->a[q], 1.0 - wv->a[q]) * rnd();
            wv->w[q] = 1.0 + 29.0 * rnd();
            wv->ph[q] = 6.283185307179586 * rnd();
        }
    }
}

/* ---- 1. closed form, Ld = Lr, constant u in the recruit branch ------------------------------ */

static void test_closed_form_recruit(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 60.0);
    double u = 0.1;
    double breaks[8] = {0.0, 0.013, 1.0, 7.5, 30.0, 31.0, 120.0, 200.0};
    double x0[3] = {0.05, 0.95, 0.0};
    enum { NO = 201 };
    double out_t[NO], out_x[NO * 3];
    for (int j = 0; j < NO; j++)
        out_t[j] = 200.0 * pow(j / (double)(NO - 1), 2.0); /* dense near t = 0, off the steps */
    struct myo_sim_stats st;
    struct myo_error err;
    enum myo_status rc =
        myo_simulate(&m, 1, breaks, 7, u_const, &u, x0, out_t, NO, out_x, NULL, &st, &err);
    CHECK(rc == MYO_OK);
    double maxdiff = 0.0;
    for (int j = 0; j < NO; j++) {
        double x[3];
        recruit_state(&m.fatigue, 60.0, u, x0[0], x0[2], out_t[j], x);
        for (int c = 0; c < 3; c++) {
            CHECK_CLOSE(out_x[3 * j + c], x[c], 1e-8, 0);
            maxdiff = fmax(maxdiff, fabs(out_x[3 * j + c] - x[c]));
        }
    }
    CHECK(st.regime_switches == 0);
    CHECK(st.max_partition_error < 1e-14);
    printf("closed form recruit: max |x - exact| = %.2e, %ld steps, %ld rejected\n", maxdiff,
           st.steps, st.rejected);
}

/* ---- 2. relax (Lr) -> recruit (Ld) -> saturated, located switch times ---------------------- */

static void test_relax_recruit_saturate(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 20.0);
    const struct myo_fatigue_params *p = &m.fatigue;
    double u = 0.3;
    double x0[3] = {0.8, 0.2, 0.0};
    /* phase A, relax with Lr: Ma(t) = Ma_ss + (Ma0 - Ma_ss) exp(-(Lr + kf) t) reaches u at t1 */
    double ma_ss = p->lr * u / (p->lr + p->kf);
    double t1 = log((x0[0] - ma_ss) / (u - ma_ss)) / (p->lr + p->kf);
    double xa[3];
    recruit_state(p, p->lr, u, x0[0], x0[2], t1, xa);
    CHECK_CLOSE(xa[0], u, 1e-14, 0);
    /* phase B, recruit with Ld from (u, Mf(t1)) until g2 = u - 1 + Mf = 0, by bisection */
    double lo = 0.0, hi = 400.0;
    for (int it = 0; it < 200; it++) {
        double mid = 0.5 * (lo + hi), xb[3];
        recruit_state(p, p->ld, u, u, xa[2], mid, xb);
        if (xb[2] < 1.0 - u)
            lo = mid;
        else
            hi = mid;
    }
    double t2 = t1 + 0.5 * (lo + hi);
    double xb2[3];
    recruit_state(p, p->ld, u, u, xa[2], t2 - t1, xb2);
    /* phase C, saturated from the state at t2 */
    double breaks[4] = {0.0, 50.0, 150.0, 300.0};
    enum { NO = 301 };
    double out_t[NO], out_x[NO * 3];
    for (int j = 0; j < NO; j++)
        out_t[j] = j < 100 ? 0.01 * j : 1.0 + (j - 100) * (299.0 / 200.0);
    struct myo_sim_stats st;
    struct myo_error err;
    enum myo_status rc =
        myo_simulate(&m, 1, breaks, 3, u_const, &u, x0, out_t, NO, out_x, NULL, &st, &err);
    CHECK(rc == MYO_OK);
    CHECK(st.regime_switches == 2);
    CHECK(st.switches_logged == 2);
    if (st.switches_logged == 2) {
        CHECK(st.switches[0].from == 0 && st.switches[0].to == 1);
        CHECK(st.switches[1].from == 1 && st.switches[1].to == 2);
        /* a switch time is as good as the state over the slope of g there: g1' = kf u = 0.0048
         * and g2' = Mf' = 0.0031 1/s, with state errors up to ~1e-10 at rtol 1e-9 */
        CHECK_CLOSE(st.switches[0].t, t1, 1e-10 / 0.0048, 0);
        CHECK_CLOSE(st.switches[1].t, t2, 1e-10 / 0.0031, 0);
        printf("relax/recruit/saturate: switch 1 at %.15f (exact %.15f, diff %.1e), "
               "switch 2 at %.12f (exact %.12f, diff %.1e)\n",
               st.switches[0].t, t1, st.switches[0].t - t1, st.switches[1].t, t2,
               st.switches[1].t - t2);
    }
    double maxdiff = 0.0;
    for (int j = 0; j < NO; j++) {
        double x[3], t = out_t[j];
        if (t <= t1)
            recruit_state(p, p->lr, u, x0[0], x0[2], t, x);
        else if (t <= t2)
            recruit_state(p, p->ld, u, u, xa[2], t - t1, x);
        else
            saturated_state(p, xb2[1], xb2[2], t - t2, x);
        for (int c = 0; c < 3; c++) {
            CHECK_CLOSE(out_x[3 * j + c], x[c], 1e-8, 0);
            maxdiff = fmax(maxdiff, fabs(out_x[3 * j + c] - x[c]));
        }
    }
    printf("relax/recruit/saturate: max |x - exact| = %.2e, %ld steps\n", maxdiff, st.steps);
    /* tighter tolerances locate both switches closer, as the state gets better */
    struct myo_sim_settings tight;
    myo_sim_settings_default(&tight);
    tight.rtol = 1e-13;
    tight.atol = 1e-15;
    rc = myo_simulate(&m, 1, breaks, 3, u_const, &u, x0, NULL, 0, NULL, &tight, &st, &err);
    CHECK(rc == MYO_OK);
    CHECK(st.switches_logged == 2);
    if (st.switches_logged == 2) {
        CHECK_CLOSE(st.switches[0].t, t1, 1e-13 / 0.0048, 0);
        CHECK_CLOSE(st.switches[1].t, t2, 1e-12 / 0.0031, 0);
        printf("  rtol 1e-13: switch times off by %.1e and %.1e, %ld steps\n",
               st.switches[0].t - t1, st.switches[1].t - t2, st.steps);
    }
}

/* ---- 3. saturation, u = 1 -------------------------------------------------------------- */

static void test_saturated(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 30.0);
    double u = 1.0;
    /* the second start sits exactly on g2 = 0 (Mf = 0) */
    const double starts[2][3] = {{0.3, 0.65, 0.05}, {0.25, 0.75, 0.0}};
    double breaks[4] = {0.0, 0.5, 100.0, 300.0};
    enum { NO = 121 };
    double out_t[NO], out_x[NO * 3];
    for (int j = 0; j < NO; j++)
        out_t[j] = j < 20 ? 0.02 * j : 0.4 + (j - 20) * (299.6 / 100.0);
    for (int s = 0; s < 2; s++) {
        struct myo_sim_stats st;
        struct myo_error err;
        enum myo_status rc = myo_simulate(&m, 1, breaks, 3, u_const, &u, starts[s], out_t, NO,
                                          out_x, NULL, &st, &err);
        CHECK(rc == MYO_OK);
        CHECK(st.regime_switches == 0);
        double maxdiff = 0.0;
        for (int j = 0; j < NO; j++) {
            double x[3];
            saturated_state(&m.fatigue, starts[s][1], starts[s][2], out_t[j], x);
            for (int c = 0; c < 3; c++) {
                CHECK_CLOSE(out_x[3 * j + c], x[c], 1e-8, 0);
                maxdiff = fmax(maxdiff, fabs(out_x[3 * j + c] - x[c]));
            }
        }
        printf("saturated (start %d): max |x - exact| = %.2e, %ld steps\n", s, maxdiff, st.steps);
    }
}

/* ---- 4. conservation and bounds under random piecewise-smooth u -------------------------- */

static void test_conservation(void)
{
    enum { N = 3, NSEG = 50, NO = 1000 };
    struct myo_muscle ms[N] = {muscle(0.016, 0.0024, 60.0, 60.0), muscle(0.05, 0.01, 60.0, 20.0),
                               muscle(0.2, 0.05, 10.0, 40.0)};
    double breaks[NSEG + 1];
    struct waves wv;
    waves_random(&wv, N, NSEG, breaks, 0.1, 2.0);
    double x0[3 * N] = {0.5, 0.2, 0.3, 0.1, 0.9, 0.0, 0.3, 0.3, 0.4};
    double out_t[NO], *out_x = malloc(NO * 3 * N * sizeof(double));
    for (int j = 0; j < NO; j++)
        out_t[j] = breaks[NSEG] * j / (NO - 1.0);
    struct myo_sim_stats st;
    struct myo_error err;
    enum myo_status rc =
        myo_simulate(ms, N, breaks, NSEG, u_waves, &wv, x0, out_t, NO, out_x, NULL, &st, &err);
    CHECK(rc == MYO_OK);
    if (rc != MYO_OK)
        printf("  error: %s\n", err.message);
    CHECK(!wv.bad_segment);
    CHECK(st.max_partition_error < 1e-12);
    double part = 0.0, lo = 1.0, hi = 0.0;
    for (int j = 0; j < NO; j++) {
        for (int i = 0; i < N; i++) {
            const double *x = out_x + 3 * (N * j + i);
            part = fmax(part, fabs(x[0] + x[1] + x[2] - 1.0));
            for (int c = 0; c < 3; c++) {
                lo = fmin(lo, x[c]);
                hi = fmax(hi, x[c]);
            }
        }
    }
    CHECK(part < 1e-12);
    CHECK(lo >= -1e-12 && hi <= 1.0 + 1e-12);
    CHECK(st.regime_switches > 10); /* the waves cross the surfaces often */
    int saw[3] = {0, 0, 0};
    for (int q = 0; q < st.switches_logged; q++)
        saw[st.switches[q].to] = 1;
    CHECK(saw[0] && saw[1] && saw[2]);
    printf("conservation: %.1f s, partition error %.2e (stats %.2e), range [%.3g, %.17g], "
           "%ld steps, %ld rejected, %ld switches\n",
           breaks[NSEG], part, st.max_partition_error, lo, hi, st.steps, st.rejected,
           st.regime_switches);
    free(out_x);
    free(wv.a);
}

/* ---- 5. against an independent fixed-step RK4 on the exact piecewise model ---------------- */

/* three muscles; segment 0 relaxes below the start, 1 drives into and out of saturation,
 * 2 oscillates across Ma */
static double u5(int segment, int i, double t)
{
    switch (segment) {
    case 0:
        return 0.2 + 0.05 * i + 0.15 * sin(20.0 * t + i);
    case 1:
        return 0.85 + 0.1 * sin(30.0 * t + 0.5 * i);
    default:
        return 0.5 + 0.1 * i + 0.3 * sin(15.0 * t - i);
    }
}

static int u5_fn(int segment, double t, double *u, void *user)
{
    (void)user;
    for (int i = 0; i < 3; i++)
        u[i] = u5(segment, i, t);
    return 0;
}

static void rk4_rhs(const struct myo_muscle *ms, int seg, double t, const double *y, double *dy)
{
    for (int i = 0; i < 3; i++)
        myo_model_fatigue_rhs(&ms[i].fatigue, u5(seg, i, t), y[3 * i], y[3 * i + 1], y[3 * i + 2],
                              dy + 3 * i);
}

static void test_against_rk4(void)
{
    struct myo_muscle ms[3] = {muscle(0.016, 0.0024, 60.0, 60.0), muscle(0.016, 0.0024, 60.0, 20.0),
                               muscle(0.3, 0.1, 40.0, 10.0)};
    double breaks[4] = {0.0, 0.3, 0.6, 1.0};
    const long steps_at[4] = {0, 30000, 60000, 100000}; /* h = 1e-5 lands on the breaks */
    const double h = 1e-5;
    double x0[9] = {0.5, 0.3, 0.2, 0.6, 0.2, 0.2, 0.4, 0.5, 0.1};
    enum { NO = 21 };
    double out_t[NO], out_x[NO * 9], ref[NO * 9];
    for (int j = 0; j < NO; j++)
        out_t[j] = 5000 * j * h; /* every 0.05 s, on the RK4 grid */
    double y[9], k1[9], k2[9], k3[9], k4[9], yt[9];
    memcpy(y, x0, sizeof y);
    memcpy(ref, x0, sizeof y);
    for (int seg = 0, jo = 1; seg < 3; seg++) {
        for (long s = steps_at[seg]; s < steps_at[seg + 1]; s++) {
            double t = s * h;
            rk4_rhs(ms, seg, t, y, k1);
            for (int c = 0; c < 9; c++)
                yt[c] = y[c] + 0.5 * h * k1[c];
            rk4_rhs(ms, seg, t + 0.5 * h, yt, k2);
            for (int c = 0; c < 9; c++)
                yt[c] = y[c] + 0.5 * h * k2[c];
            rk4_rhs(ms, seg, t + 0.5 * h, yt, k3);
            for (int c = 0; c < 9; c++)
                yt[c] = y[c] + h * k3[c];
            rk4_rhs(ms, seg, (s + 1) * h, yt, k4);
            for (int c = 0; c < 9; c++)
                y[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
            if ((s + 1) % 5000 == 0)
                memcpy(ref + 9 * jo++, y, sizeof y);
        }
    }
    struct myo_sim_stats st;
    struct myo_error err;
    enum myo_status rc =
        myo_simulate(ms, 3, breaks, 3, u5_fn, NULL, x0, out_t, NO, out_x, NULL, &st, &err);
    CHECK(rc == MYO_OK);
    double maxdiff = 0.0;
    for (int q = 0; q < NO * 9; q++) {
        CHECK_CLOSE(out_x[q], ref[q], 1e-6, 0);
        maxdiff = fmax(maxdiff, fabs(out_x[q] - ref[q]));
    }
    CHECK(st.regime_switches >= 6);
    printf("vs RK4 (h = 1e-5, 100000 steps): max diff %.2e; DP5: %ld steps, %ld rejected, "
           "%ld switches\n",
           maxdiff, st.steps, st.rejected, st.regime_switches);
}

/* ---- 6. chattering guard: trajectories that slide along a switching surface --------------- */

struct boundary_u {
    const struct myo_fatigue_params *p;
    double x0[3];
    int surface; /* 2: u = 1 - Mf*(t) on g2 = 0; 1: u = Ma*(t) on g1 = 0 */
};

static int u_boundary(int segment, double t, double *u, void *user)
{
    (void)segment;
    const struct boundary_u *b = user;
    double x[3];
    if (b->surface == 2) {
        saturated_state(b->p, b->x0[1], b->x0[2], t, x);
        u[0] = 1.0 - x[2];
    } else {
        recruit_state(b->p, 0.0, 0.0, b->x0[0], b->x0[2], t, x);
        u[0] = x[0];
    }
    return 0;
}

static void run_boundary(const struct myo_muscle *m, struct boundary_u *b, double event_band,
                         struct myo_sim_stats *st, double *maxdiff, enum myo_status *rc,
                         struct myo_error *err)
{
    enum { NSEG = 10, NO = 301 };
    double breaks[NSEG + 1], out_t[NO], out_x[NO * 3];
    for (int k = 0; k <= NSEG; k++)
        breaks[k] = 30.0 * k;
    for (int j = 0; j < NO; j++)
        out_t[j] = j;
    struct myo_sim_settings set;
    myo_sim_settings_default(&set);
    set.event_band = event_band;
    set.max_steps = 200000;
    *rc = myo_simulate(m, 1, breaks, NSEG, u_boundary, b, b->x0, out_t, NO, out_x, &set, st, err);
    *maxdiff = 0.0;
    if (*rc != MYO_OK)
        return;
    for (int j = 0; j < NO; j++) {
        double x[3];
        if (b->surface == 2)
            saturated_state(b->p, b->x0[1], b->x0[2], out_t[j], x);
        else
            recruit_state(b->p, 0.0, 0.0, b->x0[0], b->x0[2], out_t[j], x);
        for (int c = 0; c < 3; c++)
            *maxdiff = fmax(*maxdiff, fabs(out_x[3 * j + c] - x[c]));
    }
}

static void test_chattering_guard(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 20.0);
    /* baseline: u = 1 gives the very same saturated trajectory (C = Ld Mr ignores u) */
    struct boundary_u b2 = {&m.fatigue, {0.7, 0.3, 0.0}, 2};
    double breaks[2] = {0.0, 300.0}, u1 = 1.0;
    struct myo_sim_stats base;
    CHECK(myo_simulate(&m, 1, breaks, 1, u_const, &u1, b2.x0, NULL, 0, NULL, NULL, &base, NULL) ==
          MYO_OK);

    struct myo_sim_stats st;
    struct myo_error err;
    double maxdiff;
    enum myo_status rc;
    run_boundary(&m, &b2, 4.0, &st, &maxdiff, &rc, &err);
    CHECK(rc == MYO_OK);
    CHECK(maxdiff < 1e-8);
    CHECK(st.steps < 1.2 * base.steps + 100);
    CHECK(st.regime_switches < 20);
    printf("sliding on g2 = 0 (u = 1 - Mf*): %ld steps (u = 1 baseline %ld), %ld rejected, "
           "%ld switches, max |x - exact| %.2e\n",
           st.steps, base.steps, st.rejected, st.regime_switches, maxdiff);

    /* on g1 = 0 (u = Ma*, so C = 0 in both branches while Ld != Lr) */
    struct boundary_u b1 = {&m.fatigue, {0.4, 0.6, 0.0}, 1};
    /* baseline: Ld = Lr has no kink on g1 = 0 at all */
    struct myo_muscle m60 = muscle(0.016, 0.0024, 60.0, 60.0);
    struct boundary_u b60 = {&m60.fatigue, {0.4, 0.6, 0.0}, 1};
    run_boundary(&m60, &b60, 4.0, &base, &maxdiff, &rc, &err);
    CHECK(rc == MYO_OK);
    run_boundary(&m, &b1, 4.0, &st, &maxdiff, &rc, &err);
    CHECK(rc == MYO_OK);
    CHECK(maxdiff < 1e-8);
    CHECK(st.steps < 1.2 * base.steps + 100);
    CHECK(st.regime_switches < 20);
    printf("sliding on g1 = 0 (u = Ma*): %ld steps (Ld = Lr baseline %ld), %ld rejected, "
           "%ld switches, max |x - exact| %.2e\n",
           st.steps, base.steps, st.rejected, st.regime_switches, maxdiff);

    /* other bands, for the record (not asserted beyond not crashing) */
    const double bands[] = {0.0, 0.5, 1.0, 2.0, 16.0};
    for (int s = 0; s < 2; s++) {
        for (size_t q = 0; q < sizeof bands / sizeof bands[0]; q++) {
            run_boundary(&m, s == 0 ? &b2 : &b1, bands[q], &st, &maxdiff, &rc, &err);
            printf("  event_band %4.1f on g%d: %s, %ld steps, %ld rejected, %ld switches, "
                   "max |x - exact| %.2e\n",
                   bands[q], s == 0 ? 2 : 1, rc == MYO_OK ? "ok" : err.message, st.steps,
                   st.rejected, st.regime_switches, maxdiff);
        }
    }
}

/* ---- 7. bad arguments and numerical failures --------------------------------------------- */

static int u_nan(int segment, double t, double *u, void *user)
{
    (void)segment;
    (void)user;
    u[0] = t > 0.5 ? NAN : 0.5;
    return 0;
}

static int u_fail(int segment, double t, double *u, void *user)
{
    (void)user;
    u[0] = 0.5;
    return (segment == 1 && t > 1.5) ? -3 : 0;
}

static void test_bad_arguments(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 60.0);
    double u = 0.4, breaks[3] = {0.0, 1.0, 2.0}, x0[3] = {0.2, 0.8, 0.0};
    double out_t[3] = {0.0, 0.5, 2.0}, out_x[9];
    struct myo_error err;
#define SIM(mus, n, br, nseg, fn, x, ot, no, ox, set)                                              \
    myo_simulate(mus, n, br, nseg, fn, &u, x, ot, no, ox, set, NULL, &err)
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, out_t, 3, out_x, NULL) == MYO_OK);
    CHECK(SIM(NULL, 1, breaks, 2, u_const, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 0, breaks, 2, u_const, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, -1, breaks, 2, u_const, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, NULL, 2, u_const, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 0, u_const, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, NULL, x0, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, NULL, out_t, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, NULL, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, out_t, 3, NULL, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, out_t, -1, out_x, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_OK);
    double unsorted[3] = {0.0, 1.5, 1.0}, outside[3] = {0.0, 0.5, 2.5};
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, unsorted, 3, out_x, NULL) == MYO_E_INVALID);
    CHECK(strstr(err.message, "sorted") != NULL);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, outside, 3, out_x, NULL) == MYO_E_INVALID);
    double nan_t[3] = {0.0, NAN, 1.0};
    CHECK(SIM(&m, 1, breaks, 2, u_const, x0, nan_t, 3, out_x, NULL) == MYO_E_INVALID);
    double flat[3] = {0.0, 1.0, 1.0}, back[3] = {0.0, 1.0, 0.5}, inf_b[3] = {0.0, 1.0, INFINITY};
    CHECK(SIM(&m, 1, flat, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, back, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, inf_b, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    double x_nan[3] = {NAN, 0.8, 0.0}, x_neg[3] = {-0.1, 1.1, 0.0}, x_sum[3] = {0.2, 0.7, 0.0};
    CHECK(SIM(&m, 1, breaks, 2, u_const, x_nan, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x_neg, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(SIM(&m, 1, breaks, 2, u_const, x_sum, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    struct myo_muscle bad = m;
    bad.fatigue.ld = 0.0;
    CHECK(SIM(&bad, 1, breaks, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(strcmp(err.pointer, "/muscles/0/fatigue/ld") == 0);
    bad = m;
    bad.fatigue.kr = NAN;
    CHECK(SIM(&bad, 1, breaks, 2, u_const, x0, NULL, 0, NULL, NULL) == MYO_E_INVALID);
    CHECK(strcmp(err.pointer, "/muscles/0/fatigue/kr") == 0);

    struct myo_sim_settings set;
    myo_sim_settings_default(&set);
    CHECK(myo_sim_settings_validate(&set, NULL) == MYO_OK);
    const struct myo_sim_settings bads[] = {
        {0.0, 1e-11, 0.0, 100, 1e-12},   {1e-9, 0.0, 0.0, 100, 1e-12},
        {1e-9, 1e-11, -1.0, 100, 1e-12}, {1e-9, 1e-11, 0.0, 0, 1e-12},
        {1e-9, 1e-11, 0.0, 100, -1.0},   {NAN, 1e-11, 0.0, 100, 1e-12},
    };
    for (size_t q = 0; q < sizeof bads / sizeof bads[0]; q++)
        CHECK(SIM(&m, 1, breaks, 2, u_const, x0, NULL, 0, NULL, &bads[q]) == MYO_E_INVALID);

    /* numerical failures and a failing callback: an error, no crash, a message */
    CHECK(myo_simulate(&m, 1, breaks, 2, u_nan, NULL, x0, NULL, 0, NULL, NULL, NULL, &err) ==
          MYO_E_NUMERIC);
    CHECK(strstr(err.message, "not finite") != NULL);
    CHECK(myo_simulate(&m, 1, breaks, 2, u_fail, NULL, x0, NULL, 0, NULL, NULL, NULL, &err) ==
          MYO_E_INVALID);
    CHECK(strstr(err.message, "returned -3") != NULL);
    set.max_steps = 5;
    struct myo_sim_stats st;
    CHECK(myo_simulate(&m, 1, breaks, 2, u_const, &u, x0, out_t, 3, out_x, &set, &st, &err) ==
          MYO_E_NUMERIC);
    CHECK(strstr(err.message, "max_steps") != NULL);
    CHECK(st.steps + st.rejected == 5);
    CHECK(myo_simulate(&m, 1, breaks, 2, u_const, &u, x0, out_t, 3, out_x, NULL, NULL, NULL) ==
          MYO_OK); /* err may be NULL */
#undef SIM
}

/* ---- outputs at the start, duplicates, h_max ---------------------------------------------- */

static void test_outputs(void)
{
    struct myo_muscle m = muscle(0.016, 0.0024, 60.0, 20.0);
    double u = 0.6, breaks[3] = {2.0, 2.5, 4.0}, x0[3] = {0.1, 0.9, 0.0};
    double out_t[6] = {2.0, 2.0, 2.5, 2.5, 3.3, 4.0}, out_x[18];
    struct myo_sim_settings set;
    myo_sim_settings_default(&set);
    set.h_max = 0.01;
    struct myo_sim_stats st;
    CHECK(myo_simulate(&m, 1, breaks, 2, u_const, &u, x0, out_t, 6, out_x, &set, &st, NULL) ==
          MYO_OK);
    CHECK(out_x[0] == x0[0] && out_x[3] == x0[0] && out_x[5] == x0[2]);
    CHECK(out_x[6] == out_x[9] && out_x[7] == out_x[10]);
    CHECK(st.steps >= 200);
    for (int j = 0; j < 6; j++) {
        double x[3];
        recruit_state(&m.fatigue, 60.0, u, x0[0], x0[2], out_t[j] - 2.0, x);
        for (int c = 0; c < 3; c++)
            CHECK_CLOSE(out_x[3 * j + c], x[c], 1e-9, 0);
    }
}

/* ---- performance: 3 muscles, 600 s, 6000 segments ----------------------------------------- */

static void test_performance(void)
{
    enum { N = 3, NSEG = 6000, NO = 6001 };
    struct myo_muscle ms[N] = {muscle(0.016, 0.0024, 60.0, 60.0), muscle(0.016, 0.0024, 60.0, 20.0),
                               muscle(0.016, 0.0024, 60.0, 60.0)};
    double *breaks = malloc((NSEG + 1) * sizeof(double));
    struct waves wv;
    waves_random(&wv, N, NSEG, breaks, 0.1, 0.1);
    for (int k = 0; k <= NSEG; k++)
        breaks[k] = 0.1 * k;
    double x0[3 * N] = {0.3, 0.7, 0.0, 0.2, 0.8, 0.0, 0.1, 0.9, 0.0};
    double *out_t = malloc(NO * sizeof(double)), *out_x = malloc(NO * 3 * N * sizeof(double));
    for (int j = 0; j < NO; j++)
        out_t[j] = 0.1 * j;
    struct myo_sim_stats st;
    struct myo_error err;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    enum myo_status rc =
        myo_simulate(ms, N, breaks, NSEG, u_waves, &wv, x0, out_t, NO, out_x, NULL, &st, &err);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    CHECK(rc == MYO_OK);
    CHECK(!wv.bad_segment);
    CHECK(st.max_partition_error < 1e-12);
    double secs = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    printf("performance: 3 muscles, 600 s, 6000 segments: %.3f s wall, %ld steps, %ld rejected, "
           "%ld rhs evals, %ld u calls, %ld switches, partition error %.2e\n",
           secs, st.steps, st.rejected, st.rhs_evals, st.u_evals, st.regime_switches,
           st.max_partition_error);
    free(breaks);
    free(out_t);
    free(out_x);
    free(wv.a);
}

/* The verdict reads as what it is: a failure says "failed" and by how much the moment misses,
 * and the pass threshold and the solver's band are two different numbers, both named. */
static void test_verdict(void)
{
    struct myo_verification v;
    memset(&v, 0, sizeof v);
    v.max_relative_moment_error = 0.975;
    v.max_state_error = 2e-9;
    myo_verification_judge(&v, "", 0.01, 1e-3, 0.002);
    printf("%s\n", v.message);
    CHECK(!v.passed && v.moment_error_threshold == 0.01 && v.state_error_threshold == 1e-3);
    CHECK(strncmp(v.message, "failed: ", 8) == 0);
    CHECK(strstr(v.message, "misses the demand by at most 97.5% after 0 s, more than the 1% pass "
                            "threshold (the solver's band at its grid points: 0.2%)") != NULL);
    CHECK(strstr(v.message, "within") == NULL);

    v.max_relative_moment_error = 0.002;
    v.settle_s = 1.0;
    myo_verification_judge(&v, "Fourier order 5, continuous time: ", 0.007, 1e-3, 0.002);
    printf("%s\n", v.message);
    CHECK(v.passed && strncmp(v.message, "passed: Fourier order 5, continuous time: ", 42) == 0);
    CHECK(strstr(v.message, "0.2% after 1 s, within the 0.7% pass threshold") != NULL);

    /* the moment holds but the states do not agree: still a failure, and it says which */
    v.max_state_error = 0.02;
    myo_verification_judge(&v, "", 0.01, 1e-3, 0.002);
    printf("%s\n", v.message);
    CHECK(!v.passed && strncmp(v.message, "failed: ", 8) == 0);
    CHECK(strstr(v.message, "states differ by 0.02, more than the 0.001 allowed") != NULL);
}

/* The verification checks the stimulation limits (muscle max_excitation): one muscle held on
 * two intervals, u(t) = Ma(t) + C / Ld with Ma(t) in closed form (eq. 4 with C held:
 * Ma(t) = exp(-kf t) Ma0 + (1 - exp(-kf t)) C / kf). The largest u is at an end of an interval
 * (Ma is monotone there): above the limit the verification fails and says by how much; with a
 * limit above it (or none) it passes, the rest of the verdict unchanged. */
static void test_verify_limits(void)
{
    struct myo_problem p;
    myo_problem_default(&p);
    p.n_muscles = 1;
    myo_muscle_default(&p.muscles[0]);
    snprintf(p.muscles[0].name, sizeof p.muscles[0].name, "M");
    p.muscles[0].f0max_n = 500.0;
    p.muscles[0].moment_arm_m = 0.05;
    p.horizon_s = 1.0;
    p.discretization.intervals = 2;
    struct myo_traj t;
    CHECK(myo_traj_init(&t, 1, 2, NULL) == MYO_OK);
    myo_traj_uniform_grid(&t, 1.0);
    const double kf = p.muscles[0].fatigue.kf, ld = p.muscles[0].fatigue.ld;
    const double c0 = 0.3, c1 = -0.2; /* recruit, then relax */
    t.ma[0] = 0.2;
    t.drive[0] = c0;
    t.drive[1] = c1;
    for (int k = 0; k < 2; k++) {
        struct myo_hold_map map;
        myo_hold_map_compute(&p.muscles[0].fatigue, 0.5, &map);
        t.ma[k + 1] = map.aa * t.ma[k] + map.ac * t.drive[k];
        t.mf[k + 1] = map.fa * t.ma[k] + map.ff * t.mf[k] + map.fc * t.drive[k];
    }
    double ma_half = exp(-kf * 0.5) * 0.2 + (1.0 - exp(-kf * 0.5)) * c0 / kf;
    double u_top = ma_half + c0 / ld; /* the end of the recruiting interval */
    struct myo_verification v;
    p.muscles[0].max_excitation = 0.25;
    CHECK(myo_verify(&p, &t, 3, &v, NULL, NULL) == MYO_OK);
    printf("limit 0.25: excess %.6g (closed form %.6g): %s\n", v.max_excitation_excess,
           u_top - 0.25, v.message);
    CHECK_CLOSE(v.max_excitation_excess, u_top - 0.25, 1e-12, 0);
    CHECK(!v.passed && strncmp(v.message, "failed: ", 8) == 0);
    CHECK(strstr(v.message, "exceeds its stimulation limit by") != NULL);
    /* within MYO_EXCITATION_EXCESS_MAX: measured, not a failure (the moment still fails here:
     * the trajectory holds no particular load) */
    p.muscles[0].max_excitation = u_top - 0.5e-6;
    CHECK(myo_verify(&p, &t, 3, &v, NULL, NULL) == MYO_OK);
    CHECK_CLOSE(v.max_excitation_excess, 0.5e-6, 1e-12, 0);
    CHECK(strstr(v.message, "stimulation") == NULL);
    p.muscles[0].max_excitation = u_top + 1e-9;
    CHECK(myo_verify(&p, &t, 3, &v, NULL, NULL) == MYO_OK);
    CHECK(v.max_excitation_excess == 0.0);
    char with_limit[MYO_VERIFICATION_MESSAGE_MAX];
    memcpy(with_limit, v.message, sizeof with_limit);
    p.muscles[0].max_excitation = 1.0;
    CHECK(myo_verify(&p, &t, 3, &v, NULL, NULL) == MYO_OK);
    CHECK(v.max_excitation_excess == 0.0);
    CHECK(strcmp(with_limit, v.message) == 0);
    CHECK(strstr(v.message, "stimulation") == NULL);
    myo_traj_deinit(&t);
}

int main(void)
{
    test_verdict();
    test_verify_limits();
    test_closed_form_recruit();
    test_relax_recruit_saturate();
    test_saturated();
    test_conservation();
    test_against_rk4();
    test_chattering_guard();
    test_bad_arguments();
    test_outputs();
    test_performance();
    CHECK_DONE();
}
