/* src/optimize/nlp.c — the Ipopt adapter: the only file that includes Ipopt (see nlp.h).
 *
 * DESIGN: owns one IpoptProblem for the duration of myo_nlp_solve() and nothing after it. The
 * options are fixed here so that no ./ipopt.opt or environment can change a solve: no option
 * file, no banner, no printing. Ipopt 3.11.9 has no wall-clock limit, so the deadline is
 * checked in the intermediate callback, which also carries progress and cancellation.
 */
#define _GNU_SOURCE /* RTLD_DEFAULT */
#include "nlp.h"

/* HSLLoader.h declares its LSL_is*available() functions without (void) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#include <HSLLoader.h>
#pragma GCC diagnostic pop
#include <IpStdCInterface.h>
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "linalg/frontal.h"

struct adapter {
    const struct myo_nlp *nlp;
    const struct myo_nlp_settings *settings;
    int last_iteration;
    bool timed_out;
    bool cancelled;
    bool callback_failed;
    double eval_s; /* time spent in the model's callbacks */
};

double myo_nlp_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static Bool cb_f(Index n, Number *x, Bool new_x, Number *f, UserDataPtr user)
{
    struct adapter *a = user;
    double t0 = myo_nlp_now();
    int rc = a->nlp->eval_f(a->nlp->self, x, f);
    a->eval_s += myo_nlp_now() - t0;
    if (rc < 0)
        a->callback_failed = true;
    return rc == 0;
}

static Bool cb_grad_f(Index n, Number *x, Bool new_x, Number *grad, UserDataPtr user)
{
    struct adapter *a = user;
    double t0 = myo_nlp_now();
    int rc = a->nlp->eval_grad_f(a->nlp->self, x, grad);
    a->eval_s += myo_nlp_now() - t0;
    if (rc < 0)
        a->callback_failed = true;
    return rc == 0;
}

static Bool cb_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr user)
{
    struct adapter *a = user;
    double t0 = myo_nlp_now();
    int rc = a->nlp->eval_g(a->nlp->self, x, g);
    a->eval_s += myo_nlp_now() - t0;
    if (rc < 0)
        a->callback_failed = true;
    return rc == 0;
}

static Bool cb_jac(Index n, Number *x, Bool new_x, Index m, Index nele, Index *row, Index *col,
                   Number *values, UserDataPtr user)
{
    struct adapter *a = user;
    double t0 = myo_nlp_now();
    int rc = values == NULL ? a->nlp->jac_structure(a->nlp->self, row, col)
                            : a->nlp->jac_values(a->nlp->self, x, values);
    a->eval_s += myo_nlp_now() - t0;
    if (rc < 0)
        a->callback_failed = true;
    return rc == 0;
}

static Bool cb_hess(Index n, Number *x, Bool new_x, Number obj_factor, Index m, Number *lambda,
                    Bool new_lambda, Index nele, Index *row, Index *col, Number *values,
                    UserDataPtr user)
{
    struct adapter *a = user;
    double t0 = myo_nlp_now();
    int rc = values == NULL ? a->nlp->hess_structure(a->nlp->self, row, col)
                            : a->nlp->hess_values(a->nlp->self, x, obj_factor, lambda, values);
    a->eval_s += myo_nlp_now() - t0;
    if (rc < 0)
        a->callback_failed = true;
    return rc == 0;
}

static Bool cb_intermediate(Index alg_mod, Index iter, Number obj, Number inf_pr, Number inf_du,
                            Number mu, Number d_norm, Number reg, Number alpha_du, Number alpha_pr,
                            Index ls_trials, UserDataPtr user)
{
    struct adapter *a = user;
    const struct myo_nlp_settings *s = a->settings;
    a->last_iteration = iter;
    double now = myo_nlp_now();
    if (s->hooks != NULL && s->hooks->progress != NULL) {
        struct myo_progress p = {
            .iteration = s->iteration_offset + iter,
            .pass = s->pass,
            .objective = obj,
            .inf_pr = inf_pr,
            .inf_du = inf_du,
            .elapsed_s = now - s->start_s,
        };
        if (s->hooks->progress(&p, s->hooks->user) != 0) {
            a->cancelled = true;
            return FALSE;
        }
    }
    if (s->deadline_s > 0 && now > s->deadline_s) {
        a->timed_out = true;
        return FALSE;
    }
    return TRUE;
}

/* Ipopt 3.11 times every step of every iteration (IpTimedTask.hpp) with its CpuTime() and
 * SysTime() (IpUtils.cpp), each a getrusage() system call, about 250 per iteration, and cannot
 * be told not to (3.14 does it only on request, coin-or/Ipopt#299). On this VM a system call is
 * expensive: they were 14-19 % of the CPU time of a 3-muscle `fatigue` solve (measured,
 * docs/performance.md). Nothing reads those timings: no statistics are printed (print_level 0)
 * and the time limit is the intermediate callback's wall clock, not max_cpu_time. So these two
 * definitions take the place of Ipopt's: libipopt calls them through its PLT, and the dynamic
 * linker binds those calls to the executable's definitions first (the link exports them, since
 * libipopt.so refers to them). CPU time becomes the monotonic clock (from the vDSO, no system
 * call; Ipopt's was the whole process's, across a daemon's worker threads, so no truer), system
 * time 0. The iterates are the same to the last bit (Ipopt's algorithm never reads them); where
 * the symbols are not interposed (an Ipopt built otherwise) Ipopt's own run, only slower.
 * tests/unit/test_solve.c checks that the process binds to these. */
double myo_ipopt_cpu_time(void) __asm__("_ZN5Ipopt7CpuTimeEv");
double myo_ipopt_sys_time(void) __asm__("_ZN5Ipopt7SysTimeEv");

double myo_ipopt_cpu_time(void)
{
    return myo_nlp_now();
}

double myo_ipopt_sys_time(void)
{
    return 0.0;
}

/* MUMPS orders its matrices with SCOTCH, whose pseudo-random generator is process state: left
 * alone, a second solve of the same problem in one process starts from another seed and can end
 * differently (measured in myoshared's workers). Put it back to its initial seed before every
 * solve. SCOTCH is MUMPS's dependency, not ours: looked up at run time, skipped if absent. */
static void reset_ordering_seed(void)
{
    void (*reset)(void) = NULL;
    *(void **)&reset = dlsym(RTLD_DEFAULT, "SCOTCH_randomReset");
    if (reset != NULL)
        reset();
}

/* Our frontal factorization (frontal.h) in Ipopt's slot for HSL MA27: Ipopt 3.11 loads MA27
 * at run time and takes the four routines from LSL_setMA27() (HSLLoader.h). Ipopt keeps ikeep
 * from the analysis and a, iw from the factorization, which is all the state frontal.c has.
 * The MA27 conventions Ipopt reads (IpMa27TSolverInterface.cpp): INFO(1) 0, -3 / -4 with the
 * length needed in INFO(2), 3 for a singular matrix; INFO(5), INFO(6) the lengths of a and iw
 * recommended by the analysis; INFO(15) the negative eigenvalues; CNTL(1) the pivot tolerance. */
enum { MA27_FAILED = -7 }; /* not an MA27 code: Ipopt ends the solve with an error */

/* a length Ipopt can hold: it multiplies the lengths we ask for by ma27_meminc_factor (2) in
 * int arithmetic */
static bool fits(size_t v)
{
    return v <= (size_t)INT_MAX / 4;
}

static void ma27_init(ipfint *icntl, double *cntl)
{
    memset(icntl, 0, 30 * sizeof *icntl);
    memset(cntl, 0, 5 * sizeof *cntl);
    cntl[0] = 0.1;
}

static void ma27_analyse(ipfint *n, ipfint *nz, const ipfint *irn, const ipfint *icn, ipfint *iw,
                         ipfint *liw, ipfint *ikeep, ipfint *iw1, ipfint *nsteps, ipfint *iflag,
                         ipfint *icntl, double *cntl, ipfint *info, double *ops)
{
    memset(info, 0, 20 * sizeof *info);
    *nsteps = 1; /* Ipopt sizes the solve's workspaces by nsteps and maxfrt: we need none */
    *ops = 0.0;
    /* the analysis runs once per Ipopt solve: its workspace is ours, not Ipopt's iw (which
     * MA27 sizes from the entries alone) */
    int *work = malloc(sizeof(int) * myo_frontal_analyse_work(*n, *nz));
    if (work == NULL) {
        info[0] = MA27_FAILED;
        return;
    }
    struct myo_frontal_info fi;
    myo_frontal_analyse(*n, *nz, irn, icn, ikeep, work, &fi);
    free(work);
    if (fi.status != MYO_FRONTAL_OK || !fits(fi.need_doubles) || !fits(fi.need_ints)) {
        info[0] = fi.status == MYO_FRONTAL_BAD_INDEX ? 1 : MA27_FAILED;
        return;
    }
    info[4] = (int)fi.need_doubles;
    info[5] = (int)fi.need_ints;
}

static void ma27_factor(ipfint *n, ipfint *nz, const ipfint *irn, const ipfint *icn, double *a,
                        ipfint *la, ipfint *iw, ipfint *liw, ipfint *ikeep, ipfint *nsteps,
                        ipfint *maxfrt, ipfint *iw1, ipfint *icntl, double *cntl, ipfint *info)
{
    memset(info, 0, 20 * sizeof *info);
    *maxfrt = 1;
    struct myo_frontal_info fi;
    myo_frontal_factor(*n, *nz, irn, icn, a, (size_t)*la, iw, (size_t)*liw, ikeep, cntl[0], &fi);
    switch (fi.status) {
    case MYO_FRONTAL_OK:
        break;
    case MYO_FRONTAL_SINGULAR:
        info[0] = 3;
        break;
    case MYO_FRONTAL_NEED_INTS:
        info[0] = fits(fi.need_ints) ? -3 : MA27_FAILED;
        info[1] = fits(fi.need_ints) ? (int)fi.need_ints : 0;
        break;
    case MYO_FRONTAL_NEED_DOUBLES:
        info[0] = fits(fi.need_doubles) ? -4 : MA27_FAILED;
        info[1] = fits(fi.need_doubles) ? (int)fi.need_doubles : 0;
        break;
    default: /* a NaN, a bad index, a front too wide */
        info[0] = MA27_FAILED;
        break;
    }
    info[14] = fi.negative_eigenvalues;
}

static void ma27_solve(ipfint *n, double *a, ipfint *la, ipfint *iw, ipfint *liw, double *w,
                       ipfint *maxfrt, double *rhs, ipfint *iw1, ipfint *nsteps, ipfint *icntl,
                       double *cntl)
{
    myo_frontal_solve(*n, a, iw, rhs);
}

static void register_frontal(void)
{
    LSL_setMA27(ma27_analyse, ma27_factor, ma27_solve, ma27_init);
}

static void set_str(IpoptProblem p, const char *key, const char *val)
{
    /* the 3.11 C interface takes char *, it does not modify them */
    AddIpoptStrOption(p, (char *)key, (char *)val);
}

static enum myo_outcome map_status(enum ApplicationReturnStatus st, const struct adapter *a,
                                   const char **why)
{
    switch (st) {
    case Solve_Succeeded:
        *why = "converged to the requested tolerance";
        return MYO_OUTCOME_OPTIMAL;
    case Solved_To_Acceptable_Level:
        *why = "converged to Ipopt's acceptable tolerance";
        return MYO_OUTCOME_ACCEPTABLE;
    case Infeasible_Problem_Detected:
        *why = "Ipopt converged to a point of locally minimal infeasibility";
        return MYO_OUTCOME_INFEASIBLE;
    case User_Requested_Stop:
        if (a->cancelled) {
            *why = "cancelled by the caller";
            return MYO_OUTCOME_CANCELLED;
        }
        *why = "the time limit was reached";
        return MYO_OUTCOME_TIME_LIMIT;
    case Maximum_Iterations_Exceeded:
        *why = "the iteration limit was reached";
        return MYO_OUTCOME_ITERATION_LIMIT;
    case Maximum_CpuTime_Exceeded:
        *why = "the time limit was reached";
        return MYO_OUTCOME_TIME_LIMIT;
    case Restoration_Failed:
        *why = "Ipopt's restoration phase failed (likely infeasible)";
        return MYO_OUTCOME_INFEASIBLE;
    case Search_Direction_Becomes_Too_Small:
        *why = "the search direction became too small";
        return MYO_OUTCOME_ACCEPTABLE;
    case Diverging_Iterates:
        *why = "the iterates diverged";
        return MYO_OUTCOME_ERROR;
    case Insufficient_Memory:
        *why = "Ipopt ran out of memory";
        return MYO_OUTCOME_ERROR;
    default:
        *why = a->callback_failed ? "a model evaluation failed" : "Ipopt failed internally";
        return MYO_OUTCOME_ERROR;
    }
}

enum myo_status myo_nlp_solve(const struct myo_nlp *nlp, const struct myo_nlp_settings *settings,
                              double *x, struct myo_nlp_report *report, struct myo_error *err)
{
    enum myo_status rc = MYO_OK;
    IpoptProblem ip = NULL;
    double *buf = malloc(sizeof(double) * (2 * (size_t)nlp->n + 3 * (size_t)nlp->m + 1));
    if (buf == NULL)
        return myo_error_set(err, MYO_E_NOMEM, "", "no memory for the optimizer's bounds");
    double *x_l = buf, *x_u = x_l + nlp->n, *g_l = x_u + nlp->n, *g_u = g_l + nlp->m;
    double *g = g_u + nlp->m;
    if (nlp->bounds(nlp->self, x_l, x_u, g_l, g_u) != 0) {
        rc = myo_error_set(err, MYO_E_INTERNAL, "", "the transcription's bounds failed");
        goto fail;
    }
    ip = CreateIpoptProblem(nlp->n, x_l, x_u, nlp->m, g_l, g_u, nlp->nnz_jac, nlp->nnz_hess, 0,
                            cb_f, cb_g, cb_grad_f, cb_jac, cb_hess);
    if (ip == NULL) {
        rc = myo_error_set(err, MYO_E_SOLVER, "", "Ipopt rejected the problem definition");
        goto fail;
    }
    set_str(ip, "option_file_name", "");
    set_str(ip, "sb", "yes");
    AddIpoptIntOption(ip, "print_level", settings->derivative_check ? 5 : 0);
    AddIpoptNumOption(ip, "tol", settings->tolerance);
    AddIpoptIntOption(ip, "max_iter", settings->max_iterations);
    AddIpoptNumOption(ip, "obj_scaling_factor", settings->obj_scaling);
    /* measured on the paper scenario (docs/performance.md): with the path rows as bounds
     * (collocation.c) the adaptive barrier needs the fewest iterations (fatigue, 20 s: 159
     * against 286 for monotone at 300 intervals, 344 against 540 at 1000); SCOTCH ordering and
     * MUMPS without scaling or its 1000 % memory reserve make each factorization 3-4x cheaper */
    set_str(ip, "mu_strategy", settings->near_optimum ? "monotone" : "adaptive");
    if (settings->near_optimum)
        /* measured (docs/performance.md): activation held from the static strategy, far from
         * the endurance limit, 30 muscles, 600 s: 10 -> 8 iterations; from rest worse */
        AddIpoptNumOption(ip, "mu_init", 1e-6);
    if (settings->frontal) {
        static pthread_once_t once = PTHREAD_ONCE_INIT;
        pthread_once(&once, register_frontal);
        set_str(ip, "linear_solver", "ma27");
        set_str(ip, "linear_system_scaling", "none");
        AddIpoptNumOption(ip, "ma27_liw_init_factor", 1.0);
        AddIpoptNumOption(ip, "ma27_la_init_factor", 1.0);
        AddIpoptNumOption(ip, "ma27_meminc_factor", 2.0);
    } else {
        set_str(ip, "linear_solver", "mumps");
        AddIpoptIntOption(ip, "mumps_mem_percent", 10);
        AddIpoptIntOption(ip, "mumps_scaling", 0);
        AddIpoptIntOption(ip, "mumps_permuting_scaling", 0);
        AddIpoptIntOption(ip, "mumps_pivot_order", 3);
    }
    set_str(ip, "hessian_approximation", "exact");
    AddIpoptNumOption(ip, "bound_relax_factor", 0.0);
    if (settings->warm_start) {
        /* a refinement pass starts next to the previous optimum: start with a small barrier
         * and do not push the iterate far from it */
        AddIpoptNumOption(ip, "mu_init", 1e-5);
        AddIpoptNumOption(ip, "bound_push", 1e-8);
        AddIpoptNumOption(ip, "bound_frac", 1e-8);
    }
    if (settings->derivative_check) {
        set_str(ip, "derivative_test", "second-order");
        AddIpoptNumOption(ip, "derivative_test_tol", 1e-5);
        set_str(ip, "derivative_test_print_all", "no");
        /* the checker otherwise evaluates at random points up to 10 away: unphysical states
         * whose huge objective drowns the finite differences in round-off */
        AddIpoptNumOption(ip, "point_perturbation_radius", 0.0);
    }
    SetIntermediateCallback(ip, cb_intermediate);
    struct adapter a = {.nlp = nlp, .settings = settings, .last_iteration = 0};
    double obj = NAN;
    reset_ordering_seed();
    enum ApplicationReturnStatus st = IpoptSolve(ip, x, g, &obj, NULL, NULL, NULL, &a);

    const char *why = "";
    memset(report, 0, sizeof *report);
    report->outcome = map_status(st, &a, &why);
    report->iterations = a.last_iteration;
    report->eval_time_s = a.eval_s;
    snprintf(report->message, sizeof report->message, "%s (Ipopt status %d)", why, (int)st);
    /* the objective and violation of the point we return, recomputed: Ipopt reports scaled */
    if (nlp->eval_f(nlp->self, x, &obj) != 0 || nlp->eval_g(nlp->self, x, g) != 0) {
        report->objective = NAN;
        report->constraint_violation = INFINITY;
    } else {
        double viol = 0.0;
        for (int j = 0; j < nlp->m; j++) {
            double v = fmax(g_l[j] - g[j], g[j] - g_u[j]);
            if (v > viol)
                viol = v;
        }
        for (int j = 0; j < nlp->n; j++) {
            double v = fmax(x_l[j] - x[j], x[j] - x_u[j]);
            if (v > viol)
                viol = v;
        }
        report->objective = obj;
        report->constraint_violation = viol;
    }
fail:
    if (ip != NULL)
        FreeIpoptProblem(ip);
    free(buf);
    return rc;
}
