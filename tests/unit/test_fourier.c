/* tests/unit/test_fourier.c — the Fourier transcription (paper eq. 12): its first-order-hold
 * step map against a fine RK4 integration (including kr = 0 and the double eigenvalue
 * kr = L + kf), its gradient, Jacobian and Hessian of the Lagrangian against central finite
 * differences, and its node states and coefficients against an independent evaluation of the
 * series. */
#include <stdbool.h>
#include <string.h>

#include "check.h"
#include "nlp_check.h"
#include "model/model.h"
#include "model/trajectory.h"
#include "transcribe/fourier.h"
#include "transcribe/static_opt.h"

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)((*s >> 8) & 0xffff) / 65536.0;
}

/* RK4 on Ma' = L u - (L + kf) Ma, Mf' = kf Ma - kr Mf with u linear from u0 to u1 over h. */
static void rk4(const struct myo_fatigue_params *p, double h, double u0, double u1, double *ma,
                double *mf)
{
    int steps = 40000;
    double dt = h / steps, L = p->ld, kf = p->kf, kr = p->kr, a = *ma, f = *mf;
#define U(t) (u0 + (u1 - u0) * (t) / h)
    for (int s = 0; s < steps; s++) {
        double t = s * dt;
        double k1a = L * U(t) - (L + kf) * a, k1f = kf * a - kr * f;
        double a2 = a + 0.5 * dt * k1a, f2 = f + 0.5 * dt * k1f;
        double k2a = L * U(t + 0.5 * dt) - (L + kf) * a2, k2f = kf * a2 - kr * f2;
        double a3 = a + 0.5 * dt * k2a, f3 = f + 0.5 * dt * k2f;
        double k3a = L * U(t + 0.5 * dt) - (L + kf) * a3, k3f = kf * a3 - kr * f3;
        double a4 = a + dt * k3a, f4 = f + dt * k3f;
        double k4a = L * U(t + dt) - (L + kf) * a4, k4f = kf * a4 - kr * f4;
        a += dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a);
        f += dt / 6 * (k1f + 2 * k2f + 2 * k3f + k4f);
    }
#undef U
    *ma = a;
    *mf = f;
}

/* Every weight of the map, column by column, against RK4 from the unit inputs. */
static void check_foh_map(void)
{
    const struct myo_fatigue_params ps[] = {
        {0.016, 0.0024, 60, 60},       /* Table 1 */
        {0.2, 0.0, 60, 60},            /* no recovery */
        {0.5, 2.5, 2, 2},              /* kr = L + kf: double eigenvalue */
        {0.5, 2.5 + 1e-7, 2, 2},       /* nearly so */
        {0.5, 2.5 + 1.0 / 0.7, 2, 2},  /* (a - kr) h = 1: the two branches of the quotient */
        {0.5, 2.5 + 1.01 / 0.7, 2, 2}, /* just past it */
        {3.0, 9.0, 0.5, 0.5},          /* kr > L + kf */
    };
    const double hs[] = {0.0667, 0.7, 3.0};
    for (size_t c = 0; c < sizeof ps / sizeof ps[0]; c++) {
        for (size_t j = 0; j < sizeof hs / sizeof hs[0]; j++) {
            double h = hs[j];
            struct myo_foh_map m;
            myo_foh_map_compute(&ps[c], h, &m);
            /* columns: Ma(0), Mf(0), u0, u1 */
            const double in[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
            const double want_a[4] = {m.aa, 0.0, m.a0, m.a1};
            const double want_f[4] = {m.fa, m.ff, m.f0, m.f1};
            for (int col = 0; col < 4; col++) {
                double ma = in[col][0], mf = in[col][1];
                rk4(&ps[c], h, in[col][2], in[col][3], &ma, &mf);
                CHECK_CLOSE(want_a[col], ma, 1e-13, 1e-11);
                CHECK_CLOSE(want_f[col], mf, 1e-13, 1e-11);
            }
        }
    }
    /* continuity across the switch between the series and the difference quotient */
    struct myo_fatigue_params lo = {0.5, 2.5 + (1.0 - 1e-9) / 0.7, 2, 2};
    struct myo_fatigue_params hi = {0.5, 2.5 + (1.0 + 1e-9) / 0.7, 2, 2};
    struct myo_foh_map ml, mh;
    myo_foh_map_compute(&lo, 0.7, &ml);
    myo_foh_map_compute(&hi, 0.7, &mh);
    CHECK_CLOSE(ml.f0, mh.f0, 0, 1e-8);
    CHECK_CLOSE(ml.f1, mh.f1, 0, 1e-8);
}

static void setup(struct myo_problem *p, enum myo_objective_kind kind, enum myo_initial_kind init,
                  int intervals, int order)
{
    myo_problem_default(p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), p);
    p->objective.kind = kind;
    p->horizon_s = 4.0;
    p->discretization.method = MYO_METHOD_FOURIER;
    p->discretization.intervals = intervals;
    p->discretization.order = order;
    p->initial_state.kind = init;
    p->muscles[2].recruitment.order = MYO_RECRUIT_REVERSE;
    /* rates that make the fatigue states move visibly over the short horizon */
    for (int i = 0; i < p->n_muscles; i++) {
        p->muscles[i].fatigue.kf = 0.1 + 0.05 * i;
        p->muscles[i].fatigue.kr = 0.05;
        p->muscles[i].fatigue.ld = p->muscles[i].fatigue.lr = 20.0;
    }
}

/* A physical point: u around 0.35 with small harmonics, so the states stay inside [0, 1]. */
static void physical_point(const struct myo_problem *p, const struct myo_fourier *f, double *x,
                           unsigned *seed)
{
    int q = 2 * p->discretization.order + 1;
    double coef[3 * (2 * MYO_FOURIER_ORDER_MAX + 1)];
    for (int i = 0; i < p->n_muscles; i++) {
        coef[i * q] = 0.3 + 0.05 * i;
        for (int j = 1; j < q; j++)
            coef[i * q + j] = 0.06 * (rnd(seed) - 0.5);
    }
    myo_fourier_set_coefficients(f, coef, x);
}

/* Gradient, Jacobian and Hessian of the Lagrangian against central differences. */
static void check_derivatives(const struct myo_problem *p, bool impulse)
{
    struct myo_fourier *f = NULL;
    CHECK(myo_fourier_new(p, 0.01, impulse, &f, NULL) == MYO_OK);
    const struct myo_nlp *nlp = myo_fourier_nlp(f);
    int n = nlp->n, m = nlp->m;
    double *x = calloc(n, sizeof(double)), *lam = malloc(sizeof(double) * m);
    int nodes = (p->discretization.intervals + 1) * p->n_muscles;
    double *ma = malloc(sizeof(double) * nodes), *mf = malloc(sizeof(double) * nodes);
    unsigned seed = 11;
    physical_point(p, f, x, &seed);
    myo_fourier_node_states(f, x, ma, mf);
    for (int e = 0; e < nodes; e++) {
        CHECK(ma[e] >= 0.0 && ma[e] < 1.0);
        CHECK(mf[e] >= 0.0 && mf[e] < 1.0 && ma[e] + mf[e] < 1.0);
    }
    for (int j = 0; j < m; j++)
        lam[j] = rnd(&seed) - 0.5;
    double f0;
    CHECK(nlp->eval_f(nlp->self, x, &f0) == 0);
    CHECK(f0 > 0.0);
    check_nlp_derivatives(nlp, x, lam, 0.7, 1e-8, 1e-8, 0.0);
    free(x), free(lam), free(ma), free(mf);
    myo_fourier_free(f);
}

/* The node states, the excitation rows and the paper's coefficients against an independent
 * evaluation: u(t_k) from alpha, beta and eq. (12), the states by the step map. */
static void check_states(const struct myo_problem *p)
{
    struct myo_fourier *f = NULL;
    CHECK(myo_fourier_new(p, 0.01, true, &f, NULL) == MYO_OK);
    const struct myo_nlp *nlp = myo_fourier_nlp(f);
    int n = p->n_muscles, N = p->discretization.intervals, order = p->discretization.order;
    int q = 2 * order + 1;
    double *x = calloc(nlp->n, sizeof(double)), *g = malloc(sizeof(double) * nlp->m);
    double *coef = malloc(sizeof(double) * n * q), *back = malloc(sizeof(double) * n * q);
    double *ma = malloc(sizeof(double) * (N + 1) * n), *mf = malloc(sizeof(double) * (N + 1) * n);
    unsigned seed = 5;
    physical_point(p, f, x, &seed);
    myo_fourier_coefficients(f, x, coef);
    double *y = calloc(nlp->n, sizeof(double));
    myo_fourier_set_coefficients(f, coef, y);
    for (int j = 0; j < nlp->n; j++)
        CHECK_CLOSE(y[j], x[j], 1e-12, 1e-10);
    myo_fourier_coefficients(f, y, back);
    for (int j = 0; j < n * q; j++)
        CHECK_CLOSE(back[j], coef[j], 1e-12, 1e-9);
    myo_fourier_node_states(f, x, ma, mf);
    nlp->eval_g(nlp->self, x, g);
    double w0 = myo_fourier_omega0(p), h = p->horizon_s / N;
    CHECK_CLOSE(w0, M_PI / p->horizon_s, 0, 1e-15);
    double phi[2 * MYO_FOURIER_ORDER_MAX + 1];
    for (int i = 0; i < n; i++) {
        const struct myo_fatigue_params *fp = &p->muscles[i].fatigue;
        struct myo_foh_map map;
        myo_foh_map_compute(fp, h, &map);
        double u_prev = 0.0, a = 0.0, b = 0.0;
        for (int k = 0; k <= N; k++) {
            myo_fourier_basis(order, w0, k * h, phi);
            double u = 0.0;
            for (int j = 0; j < q; j++)
                u += coef[i * q + j] * phi[j];
            if (k == 0) {
                /* holding: Ma(0) in equilibrium with u(0); rest: 0 */
                a = p->initial_state.kind == MYO_INITIAL_REST ? 0.0
                                                              : fp->ld * u / (fp->ld + fp->kf);
                b = 0.0;
            } else {
                double a1 = map.aa * a + map.a0 * u_prev + map.a1 * u;
                b = map.fa * a + map.ff * b + map.f0 * u_prev + map.f1 * u;
                a = a1;
            }
            CHECK_CLOSE(ma[k * n + i], a, 1e-12, 1e-10);
            CHECK_CLOSE(mf[k * n + i], b, 1e-12, 1e-10);
            int r = k * (3 * n + 1) + 3 * i;
            CHECK_CLOSE(g[r], u, 1e-12, 1e-10);         /* u >= 0 row */
            CHECK_CLOSE(g[r + 1], u + b, 1e-12, 1e-10); /* u + Mf <= 1 row */
            CHECK_CLOSE(g[r + 2], a + b, 1e-12, 1e-10); /* Ma + Mf <= 1 row */
            u_prev = u;
        }
    }
    /* the moment rows: sum_i F_i R_i / demand */
    double d = myo_model_demand_nm(&p->load);
    for (int k = 0; k <= N; k++) {
        double mom = 0.0;
        for (int i = 0; i < n; i++)
            mom += myo_model_force(&p->muscles[i], ma[k * n + i], mf[k * n + i]) *
                   p->muscles[i].moment_arm_m;
        CHECK_CLOSE(g[k * (3 * n + 1) + 3 * n], mom / d, 1e-12, 1e-10);
    }
    /* the objective: Simpson on the nodes of sum_i Mf^p (fatigue) equals the one computed here */
    if (p->objective.kind == MYO_OBJECTIVE_FATIGUE && N % 2 == 0) {
        double want = 0.0, fv;
        for (int k = 0; k <= N; k++) {
            double w = (k == 0 || k == N) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
            for (int i = 0; i < n; i++)
                want += w * h / 3.0 * pow(mf[k * n + i], p->objective.exponent);
        }
        nlp->eval_f(nlp->self, x, &fv);
        CHECK_CLOSE(fv, want, 1e-15, 1e-12);
    }
    free(x), free(y), free(g), free(coef), free(back), free(ma), free(mf);
    myo_fourier_free(f);
}

/* The initial guess fits the static strategy's excitation: its residual at the nodes is small
 * where the static excitation is smooth (holding, the default rates). */
static void check_initial_guess(void)
{
    struct myo_problem p;
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &p);
    p.horizon_s = 20.0;
    p.discretization.method = MYO_METHOD_FOURIER;
    p.discretization.intervals = 300;
    struct myo_traj grid;
    CHECK(myo_traj_init(&grid, 3, 300, NULL) == MYO_OK);
    myo_traj_uniform_grid(&grid, p.horizon_s);
    double endurance;
    myo_static_strategy(&p, &grid, &endurance);
    CHECK(endurance < 0.0);
    struct myo_fourier *f = NULL;
    CHECK(myo_fourier_new(&p, p.solver.moment_band, true, &f, NULL) == MYO_OK);
    const struct myo_nlp *nlp = myo_fourier_nlp(f);
    double *x = calloc(nlp->n, sizeof(double)), *g = malloc(sizeof(double) * nlp->m);
    myo_fourier_initial_guess(f, &grid, x);
    nlp->eval_g(nlp->self, x, g);
    double worst = 0.0;
    for (int k = 1; k <= 300; k++) {
        for (int i = 0; i < 3; i++) {
            double u = myo_traj_excitation(&grid, p.muscles, k < 300 ? k : 299, grid.t[k], i);
            worst = fmax(worst, fabs(g[k * 10 + 3 * i] - u));
        }
        /* the moment of the guess is within a few percent of the demand */
        CHECK(fabs(g[k * 10 + 9] - 1.0) < 0.05);
    }
    CHECK(worst < 0.02);
    free(x), free(g);
    myo_fourier_free(f);
    myo_traj_deinit(&grid);
}

int main(void)
{
    check_foh_map();
    struct myo_problem p;
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 12, 2);
    check_derivatives(&p, true);
    check_derivatives(&p, false);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 12, 2);
    check_derivatives(&p, true);
    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_REST, 13, 3);
    p.objective.exponent = 2;
    check_derivatives(&p, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_REST, 14, 3);
    check_derivatives(&p, true);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_HOLDING, 20, 5);
    p.discretization.omega0_rad_s = 2.0 * M_PI / p.horizon_s;
    check_derivatives(&p, true);

    setup(&p, MYO_OBJECTIVE_FATIGUE, MYO_INITIAL_HOLDING, 20, 4);
    check_states(&p);
    setup(&p, MYO_OBJECTIVE_ACTIVATION, MYO_INITIAL_REST, 15, 3);
    check_states(&p);
    check_initial_guess();
    CHECK_DONE();
}
