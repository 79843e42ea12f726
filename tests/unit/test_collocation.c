/* tests/unit/test_collocation.c — the exact hold transcription: its first and second
 * derivatives against central finite differences, and its dynamics rows against the closed-form
 * solution of eqs. (4)-(6) integrated independently (fine RK4). */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "nlp_check.h"
#include "model/model.h"
#include "model/trajectory.h"
#include "transcribe/collocation.h"
#include "transcribe/static_opt.h"

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)((*s >> 8) & 0xffff) / 65536.0;
}

static void setup(struct myo_problem *p, enum myo_objective_kind kind, enum myo_initial_kind init,
                  int intervals, double lr)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    p->objective.kind = kind;
    p->objective.regularization = 1e-3;
    p->horizon_s = 5.0;
    p->discretization.intervals = intervals;
    p->initial_state.kind = init;
    for (int i = 0; i < p->n_muscles; i++)
        p->muscles[i].fatigue.lr = lr;
    p->muscles[2].recruitment.order = MYO_RECRUIT_REVERSE;
}

/* Compares gradient, Jacobian and Hessian of the Lagrangian with central differences at a
 * random interior point; free_time > 0: the free-final-time transcription (its T, after the
 * states, is random too: the grid scaled to 0.1-0.4 of the horizon). */
static void check_derivatives_t(const struct myo_problem *p, bool shortfall, bool midpoint_band,
                                double free_time)
{
    struct myo_traj grid;
    CHECK(myo_traj_init(&grid, p->n_muscles, p->discretization.intervals, NULL) == MYO_OK);
    myo_traj_uniform_grid(&grid, p->horizon_s);
    if (free_time > 0.0)
        myo_traj_problem_grid(&grid, p); /* from rest: the ramp's end a node */
    struct myo_colloc *c = NULL;
    if (free_time > 0.0)
        CHECK(myo_colloc_new_free_time(p, &grid, free_time, &c, NULL) == MYO_OK);
    else
        CHECK(myo_colloc_new(p, &grid, shortfall ? 3.0 : 0.0, midpoint_band, &c, NULL) == MYO_OK);
    const struct myo_nlp *nlp = myo_colloc_nlp(c);
    int n = nlp->n, m = nlp->m;
    double *x = malloc(sizeof(double) * n), *lam = malloc(sizeof(double) * m);
    unsigned seed = 7;
    /* states in (0.1, 0.4), drives small enough that the midpoint states stay physical */
    for (int j = 0; j < n; j++)
        x[j] = 0.1 + 0.3 * rnd(&seed);
    for (int k = 0; k < p->discretization.intervals; k++)
        for (int i = 0; i < p->n_muscles; i++)
            x[k * 3 * p->n_muscles + 2 * p->n_muscles + i] = 0.02 * (rnd(&seed) - 0.5);
    for (int j = 0; j < m; j++)
        lam[j] = rnd(&seed) - 0.5;
    if (free_time > 0.0) /* after the ramp from rest: T in (ramp + 0.5, ramp + 2) */
        x[3 * p->n_muscles * p->discretization.intervals + 2 * p->n_muscles] =
            x[3 * p->n_muscles * p->discretization.intervals + 2 * p->n_muscles] * p->horizon_s +
            (p->initial_state.kind == MYO_INITIAL_REST ? p->initial_state.ramp_s : 0.0);
    check_nlp_derivatives(nlp, x, lam, 0.7, 1e-7, 1e-7, 1e-6);
    free(x), free(lam);
    myo_colloc_free(c);
    myo_traj_deinit(&grid);
}

static void check_derivatives(const struct myo_problem *p, bool shortfall, bool midpoint_band)
{
    check_derivatives_t(p, shortfall, midpoint_band, 0.0);
}

/* The hold map against RK4 with a tiny step on Ma' = C - kf Ma, Mf' = kf Ma - kr Mf. */
static void check_hold_map(void)
{
    struct myo_fatigue_params ps[3] = {
        {0.016, 0.0024, 60, 60}, {0.5, 0.5, 60, 60}, {0.2, 0.0, 60, 60}};
    for (int q = 0; q < 3; q++) {
        double ma = 0.3, mf = 0.2, c = 7.5, hstep = 0.7;
        struct myo_hold_map map;
        myo_hold_map_compute(&ps[q], hstep, &map);
        double ea = map.aa * ma + map.ac * c, ef = map.fa * ma + map.ff * mf + map.fc * c;
        int steps = 20000;
        double dt = hstep / steps, kf = ps[q].kf, kr = ps[q].kr;
        for (int s = 0; s < steps; s++) {
            double k1a = c - kf * ma, k1f = kf * ma - kr * mf;
            double a2 = ma + 0.5 * dt * k1a, f2 = mf + 0.5 * dt * k1f;
            double k2a = c - kf * a2, k2f = kf * a2 - kr * f2;
            double a3 = ma + 0.5 * dt * k2a, f3 = mf + 0.5 * dt * k2f;
            double k3a = c - kf * a3, k3f = kf * a3 - kr * f3;
            double a4 = ma + dt * k3a, f4 = mf + dt * k3f;
            double k4a = c - kf * a4, k4f = kf * a4 - kr * f4;
            ma += dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a);
            mf += dt / 6 * (k1f + 2 * k2f + 2 * k3f + k4f);
        }
        CHECK_CLOSE(ea, ma, 1e-12, 1e-12);
        CHECK_CLOSE(ef, mf, 1e-12, 1e-12);
    }
}

/* The hold map's derivatives in the step against central differences of the map itself,
 * including kr = 0 and kr = kf (where D's closed form has a removable singularity). */
static void check_hold_map_dh(void)
{
    struct myo_fatigue_params ps[4] = {
        {0.016, 0.0024, 60, 60}, {0.5, 0.5, 60, 60}, {0.2, 0.0, 60, 60}, {3.0, 0.7, 60, 60}};
    for (int q = 0; q < 4; q++) {
        for (double h = 0.01; h < 3.0; h *= 4.0) {
            struct myo_hold_map d1, d2, mp, mm, dp1, dm1, dummy;
            myo_hold_map_dh(&ps[q], h, &d1, &d2);
            double e = 1e-5 * h;
            myo_hold_map_compute(&ps[q], h + e, &mp);
            myo_hold_map_compute(&ps[q], h - e, &mm);
            myo_hold_map_dh(&ps[q], h + e, &dp1, &dummy);
            myo_hold_map_dh(&ps[q], h - e, &dm1, &dummy);
#define DH(f)                                                                                      \
    CHECK_CLOSE(d1.f, (mp.f - mm.f) / (2 * e), 1e-9, 1e-6);                                        \
    CHECK_CLOSE(d2.f, (dp1.f - dm1.f) / (2 * e), 1e-9, 1e-6)
            DH(aa);
            DH(ac);
            DH(fa);
            DH(ff);
            DH(fc);
#undef DH
        }
    }
}

/* The static strategy meets the demand at every node while it can. */
static void check_static(void)
{
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_STATIC, MYO_INITIAL_HOLDING, 100, 60);
    p.muscles[2].recruitment.order = MYO_RECRUIT_NORMAL;
    p.horizon_s = 10;
    struct myo_traj t;
    CHECK(myo_traj_init(&t, 3, 100, NULL) == MYO_OK);
    myo_traj_uniform_grid(&t, p.horizon_s);
    double endurance;
    myo_static_strategy(&p, &t, &endurance);
    CHECK(endurance < 0);
    double d = myo_model_demand_nm(&p.load);
    for (int k = 0; k <= 100; k++) {
        double mom = 0;
        for (int i = 0; i < 3; i++)
            mom += myo_model_force(&p.muscles[i], t.ma[k * 3 + i], t.mf[k * 3 + i]) *
                   p.muscles[i].moment_arm_m;
        CHECK_CLOSE(mom, d, 1e-6 * d, 0);
    }
    myo_traj_deinit(&t);
}

/* The solver's variables (the reparametrization) carry a trajectory exactly: pack then unpack
 * gives it back, and at a static-strategy point the bounds sigma >= 0 are the path constraints
 * -rho Ma_k+1 <= s_k <= Mr_k+1 evaluated directly. */
static void check_pack_roundtrip(void)
{
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 40, 20);
    p.muscles[2].recruitment.order = MYO_RECRUIT_NORMAL;
    struct myo_traj t, back;
    CHECK(myo_traj_init(&t, 3, 40, NULL) == MYO_OK);
    CHECK(myo_traj_init(&back, 3, 40, NULL) == MYO_OK);
    myo_traj_uniform_grid(&t, p.horizon_s);
    myo_traj_uniform_grid(&back, p.horizon_s);
    double endurance;
    myo_static_strategy(&p, &t, &endurance);
    struct myo_colloc *c = NULL;
    CHECK(myo_colloc_new(&p, &t, 0.0, true, &c, NULL) == MYO_OK);
    const struct myo_nlp *nlp = myo_colloc_nlp(c);
    /* the path rows are bounds now: 2n rows per interval fewer than 4n + 2 */
    CHECK(nlp->m == 40 * (2 * 3 + 2) + 1);
    double *y = malloc(sizeof(double) * nlp->n), *yl = malloc(sizeof(double) * nlp->n),
           *yu = malloc(sizeof(double) * nlp->n), *gl = malloc(sizeof(double) * nlp->m),
           *gu = malloc(sizeof(double) * nlp->m);
    myo_colloc_pack(c, &t, y);
    myo_colloc_unpack(c, y, &back);
    double worst = 0.0;
    for (int j = 0; j < 41 * 3; j++) {
        worst = fmax(worst, fabs(back.ma[j] - t.ma[j]));
        worst = fmax(worst, fabs(back.mf[j] - t.mf[j]));
    }
    for (int j = 0; j < 40 * 3; j++)
        worst = fmax(worst, fabs(back.drive[j] - t.drive[j]) / 60.0);
    CHECK(worst < 1e-14);
    CHECK(nlp->bounds(nlp->self, yl, yu, gl, gu) == 0);
    int violated_y = 0, violated_x = 0;
    for (int k = 0; k < 40; k++) {
        for (int i = 0; i < 3; i++) {
            double s = t.drive[k * 3 + i] / 60.0, rho = p.muscles[i].fatigue.lr / 60.0;
            double ma = t.ma[(k + 1) * 3 + i], mr = 1.0 - ma - t.mf[(k + 1) * 3 + i];
            bool ok_x = s >= -rho * ma - 1e-12 && s <= mr + 1e-12;
            double sig1 = y[(k + 1) * 9 + 2 * i + 1], sig2 = y[k * 9 + 6 + i];
            bool ok_y =
                sig1 >= yl[(k + 1) * 9 + 2 * i + 1] - 1e-12 && sig2 >= yl[k * 9 + 6 + i] - 1e-12;
            violated_x += !ok_x;
            violated_y += !ok_y;
            CHECK(ok_x == ok_y);
        }
    }
    printf("pack round trip: max error %.1e; path constraints violated %d (x) %d (y)\n", worst,
           violated_x, violated_y);
    free(y), free(yl), free(yu), free(gl), free(gu);
    myo_colloc_free(c);
    myo_traj_deinit(&t);
    myo_traj_deinit(&back);
}

/* Without the midpoint band rows (a relaxation, myo_colloc_new): one row fewer per interval,
 * the same rows otherwise, and myo_colloc_midpoint_excess() is what the left-out rows measure:
 * with them, the only ranged rows are the band rows (the path rows are bounds), so the excess
 * is max |g - centre| - half-width over those. At the static strategy on a coarse grid (20 s on
 * 4 intervals, the moment between nodes off the demand) and with a narrow band, it is outside. */
static void check_midpoint_excess(void)
{
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 4, 60);
    p.horizon_s = 20.0;
    p.solver.moment_band = 1e-4;
    struct myo_traj t;
    CHECK(myo_traj_init(&t, 3, 4, NULL) == MYO_OK);
    myo_traj_uniform_grid(&t, p.horizon_s);
    double endurance;
    myo_static_strategy(&p, &t, &endurance);
    struct myo_colloc *full = NULL, *relaxed = NULL;
    CHECK(myo_colloc_new(&p, &t, 0.0, true, &full, NULL) == MYO_OK);
    CHECK(myo_colloc_new(&p, &t, 0.0, false, &relaxed, NULL) == MYO_OK);
    const struct myo_nlp *nf = myo_colloc_nlp(full), *nr = myo_colloc_nlp(relaxed);
    CHECK(nf->n == nr->n);
    CHECK(nf->m == nr->m + 4);
    int mf = nf->m, mr = nr->m;
    double *y = malloc(sizeof(double) * nf->n), *yl = malloc(sizeof(double) * nf->n),
           *yu = malloc(sizeof(double) * nf->n), *gl = malloc(sizeof(double) * mf),
           *gu = malloc(sizeof(double) * mf), *g = malloc(sizeof(double) * mf),
           *gr = malloc(sizeof(double) * mf), *glr = malloc(sizeof(double) * mf),
           *gur = malloc(sizeof(double) * mf);
    myo_colloc_pack(full, &t, y);
    CHECK(nf->bounds(nf->self, yl, yu, gl, gu) == 0);
    CHECK(nr->bounds(nr->self, yl, yu, glr, gur) == 0);
    CHECK(nf->eval_g(nf->self, y, g) == 0);
    CHECK(nr->eval_g(nr->self, y, gr) == 0);
    double want = -INFINITY;
    int ranged = 0, jr = 0, same = 1;
    for (int j = 0; j < mf; j++) {
        if (gl[j] < gu[j]) {
            ranged++;
            CHECK_CLOSE(0.5 * (gu[j] - gl[j]), 1e-4, 1e-15, 0);
            want = fmax(want, fabs(g[j] - 0.5 * (gl[j] + gu[j])) - 0.5 * (gu[j] - gl[j]));
        } else {
            /* every other row is in the relaxation, in the same order */
            same &= jr < mr && g[j] == gr[jr] && gl[j] == glr[jr] && gu[j] == gur[jr];
            jr++;
        }
    }
    CHECK(ranged == 4 && jr == mr && same);
    double got_full = myo_colloc_midpoint_excess(full, y);
    double got_relaxed = myo_colloc_midpoint_excess(relaxed, y);
    printf("midpoint excess at the static strategy, 20 s on 4 intervals, band 1e-4: %.3e (rows "
           "%.3e)\n",
           got_relaxed, want);
    CHECK_CLOSE(got_full, want, 1e-14, 0);
    CHECK_CLOSE(got_relaxed, want, 1e-14, 0);
    CHECK(want > 0.0);
    free(y), free(yl), free(yu), free(gl), free(gu), free(g), free(gr), free(glr), free(gur);
    myo_colloc_free(full);
    myo_colloc_free(relaxed);
    myo_traj_deinit(&t);
}

/* From rest the end of the demand ramp is a node, with at least 16 intervals on the ramp, and
 * the grid is uniform on either side of it; holding, and a ramp on a node already, uniform. */
static void check_problem_grid(void)
{
    struct myo_problem p;
    struct myo_traj t;
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_REST, 300, 60);
    p.horizon_s = 24.0; /* h = 0.08: the ramp's end (1 s) falls inside an interval */
    CHECK(myo_traj_init(&t, 3, 300, NULL) == MYO_OK);
    myo_traj_problem_grid(&t, &p);
    int at = -1;
    for (int k = 0; k <= 300; k++)
        if (t.t[k] == p.initial_state.ramp_s)
            at = k;
    CHECK(at == 16);
    CHECK(t.t[0] == 0.0 && t.t[300] == 24.0);
    double worst = 0.0;
    for (int k = 0; k < 300; k++) {
        double h = t.t[k + 1] - t.t[k];
        double want = k < at ? 1.0 / at : 23.0 / (300 - at);
        worst = fmax(worst, fabs(h - want) / want);
    }
    CHECK(worst < 1e-12);
    /* a narrower moment band needs more ramp intervals, ceil(sqrt(0.4 / band)): the sag
     * 0.2 (h / ramp)^2 stays under half the band */
    p.solver.moment_band = 2e-4;
    myo_traj_problem_grid(&t, &p);
    CHECK(t.t[45] == 1.0 && t.t[44] < 1.0);
    p.solver.moment_band = 1e-4;
    myo_traj_problem_grid(&t, &p);
    CHECK(t.t[64] == 1.0 && t.t[63] < 1.0);
    p.solver.moment_band = 0.002;
    /* a long ramp keeps the uniform share: 300 * 6 / 24 = 75 intervals */
    p.initial_state.ramp_s = 6.0;
    myo_traj_problem_grid(&t, &p);
    CHECK(t.t[75] == 6.0);
    /* holding: the uniform grid */
    p.initial_state.kind = MYO_INITIAL_HOLDING;
    myo_traj_problem_grid(&t, &p);
    CHECK(fabs(t.t[16] - 16 * 0.08) < 1e-12 && t.t[300] == 24.0);
    myo_traj_deinit(&t);
    /* two intervals: one on the ramp, one after it */
    p.initial_state.kind = MYO_INITIAL_REST;
    p.initial_state.ramp_s = 1.0;
    CHECK(myo_traj_init(&t, 3, 2, NULL) == MYO_OK);
    myo_traj_problem_grid(&t, &p);
    CHECK(t.t[0] == 0.0 && t.t[1] == 1.0 && t.t[2] == 24.0);
    myo_traj_deinit(&t);
}

/* Stimulation limits (muscle max_excitation): the transcription gets two rows per interval for
 * each muscle with a limit in (0, 1) and none for 0 or 1; the static strategy keeps every
 * excitation within its limit (at both ends of every interval, where u is largest), holds the
 * demand at the nodes while it can, and a limit that binds shortens how long it can: with BIC
 * at 80 % of its stimulus, below the 23.0 s of the unlimited preset (measured 22.991 against
 * 22.993 s: the limit binds only near the end). A muscle at 0 stays at rest (Ma = 0, u = 0). */
static void check_limits(void)
{
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 10, 60);
    p.muscles[0].max_excitation = 0.5;
    p.muscles[1].max_excitation = 0.0;
    struct myo_traj t;
    CHECK(myo_traj_init(&t, 3, 10, NULL) == MYO_OK);
    myo_traj_uniform_grid(&t, p.horizon_s);
    struct myo_colloc *c = NULL;
    CHECK(myo_colloc_new(&p, &t, 0.0, true, &c, NULL) == MYO_OK);
    CHECK(myo_colloc_nlp(c)->m == 10 * (2 * 3 + 2 + 2) + 1); /* BIC's two rows per interval */
    myo_colloc_free(c);
    myo_traj_deinit(&t);

    /* no limits; BIC at 80 % of its stimulus; BIC at half and BRD off, a lighter load */
    double endurance[3];
    static const char *const what[3] = {"no limits", "BIC <= 0.8", "BIC <= 0.5, BRD off, 80 N"};
    for (int lim = 0; lim < 3; lim++) {
        setup(&p, MYO_OBJECTIVE_STATIC, MYO_INITIAL_HOLDING, 300, 60);
        p.muscles[2].recruitment.order = MYO_RECRUIT_NORMAL;
        p.horizon_s = 30.0;
        if (lim == 1)
            p.muscles[0].max_excitation = 0.8;
        if (lim == 2) {
            p.muscles[0].max_excitation = 0.5;
            p.muscles[2].max_excitation = 0.0;
            p.load.weight_n = 80.0; /* 22.3 N m; BIC's half and BRA: 15.4 + 17.7 N m fresh */
        }
        CHECK(myo_traj_init(&t, 3, 300, NULL) == MYO_OK);
        myo_traj_uniform_grid(&t, p.horizon_s);
        myo_static_strategy(&p, &t, &endurance[lim]);
        double d = myo_model_demand_nm(&p.load), worst = -1.0, brd = 0.0;
        double held = endurance[lim] < 0.0 ? p.horizon_s : endurance[lim], short_rel = 0.0;
        for (int k = 0; k < 300; k++) {
            for (int i = 0; i < 3; i++)
                for (int end = 0; end < 2; end++)
                    worst = fmax(worst, myo_traj_excitation(&t, p.muscles, k, t.t[k + end], i) -
                                            p.muscles[i].max_excitation);
            brd = fmax(brd, fabs(t.ma[(k + 1) * 3 + 2]) +
                                fabs(myo_traj_excitation(&t, p.muscles, k, t.t[k], 2)));
            if (t.t[k] < held - 0.2) {
                double mom = 0;
                for (int i = 0; i < 3; i++)
                    mom += myo_model_force(&p.muscles[i], t.ma[k * 3 + i], t.mf[k * 3 + i]) *
                           p.muscles[i].moment_arm_m;
                /* to round-off; within 5e-4 of it once muscles approach saturation (from
                 * 17 s on without limits: the drive bound Ld Mr holds at the end of an interval,
                 * where Mr is smallest, as the transcription's path row, so the drive that would
                 * reach the target may be cut; measured 2.3e-4 of the demand, 6e-5 when the
                 * bound was taken at the start and the plan left u above 1 - Mf there) */
                CHECK_CLOSE(mom, d, (t.t[k] < 15.0 ? 1e-6 : 5e-4) * d, 0);
                short_rel = fmax(short_rel, fabs(mom - d) / d);
            }
        }
        printf("static strategy, %s: endurance %.3f s, largest u - max_excitation %.3g, moment "
               "off the demand by %.2g of it at most\n",
               what[lim], endurance[lim], worst, short_rel);
        CHECK(worst <= 1e-12);
        if (lim == 2)
            CHECK(brd == 0.0);
        myo_traj_deinit(&t);
    }
    CHECK_CLOSE(endurance[0], 23.0, 0.1, 0);
    CHECK(endurance[1] > 0.0 && endurance[1] < endurance[0]);
}

int main(void)
{
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 6, 60);
    check_derivatives(&p, false, true);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 6, 60);
    check_derivatives(&p, false, true);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_REST, 5, 20);
    p.objective.exponent = 2;
    check_derivatives(&p, false, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_REST, 4, 20);
    p.n_muscles = 1;
    check_derivatives(&p, false, true);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 5, 60);
    check_derivatives(&p, true, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_REST, 5, 20);
    check_derivatives(&p, true, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 6, 60);
    check_derivatives(&p, false, false);
    check_hold_map();
    check_hold_map_dh();
    check_problem_grid();
    check_static();
    check_pack_roundtrip();
    check_midpoint_excess();
    check_limits();
    /* the limit rows are linear: their Jacobian, and nothing in the Hessian */
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 6, 20);
    p.muscles[0].max_excitation = 0.6;
    p.muscles[2].max_excitation = 0.3;
    p.muscles[1].max_excitation = 0.0;
    check_derivatives(&p, false, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_REST, 5, 60);
    p.muscles[1].max_excitation = 0.45;
    check_derivatives(&p, true, true);
    /* the free final time: T in every dynamics and midpoint row */
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 6, 20);
    check_derivatives_t(&p, false, true, 100.0);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 5, 60);
    p.muscles[1].max_excitation = 0.5;
    check_derivatives_t(&p, false, true, 100.0);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 4, 60);
    p.n_muscles = 1;
    check_derivatives_t(&p, false, true, 100.0);
    /* fast rates, slow drives: the T terms of the rows (kf, kr times the states) are not
     * hidden in the tolerance that the Ld-scaled drive entries set */
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 4, 2);
    for (int i = 0; i < p.n_muscles; i++) {
        p.muscles[i].fatigue.kf = 0.9;
        p.muscles[i].fatigue.kr = 0.4;
        p.muscles[i].fatigue.ld = 2.0;
    }
    check_derivatives_t(&p, false, true, 100.0);
    /* from rest: the ramp's intervals fixed, the others scaled by T - ramp */
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_REST, 6, 2);
    for (int i = 0; i < p.n_muscles; i++) {
        p.muscles[i].fatigue.kf = 0.9;
        p.muscles[i].fatigue.kr = 0.4;
        p.muscles[i].fatigue.ld = 2.0;
    }
    check_derivatives_t(&p, false, true, 100.0);
    CHECK_DONE();
}
