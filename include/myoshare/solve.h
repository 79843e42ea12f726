/* myoshare/solve.h — the one call that turns a problem into a verified result.
 *
 * Ownership: problem is borrowed for the call; result is filled (see result.h) and is the
 * caller's to myo_result_deinit(). Callbacks run on the caller's thread, inside the solve.
 *
 * The solve is synchronous and single-threaded. Ipopt 3.11.9's sequential MUMPS is not
 * thread-safe: never run two solves at once in one process (use processes, as myoshared does).
 * The first solve with the frontal factorization (solver.linear_solver) installs it as
 * Ipopt's MA27 for the whole process: a program that also calls Ipopt with HSL's MA27 should
 * set solver.linear_solver to MYO_LINEAR_MUMPS.
 *
 * Reproducibility: MUMPS orders its matrices with SCOTCH, which runs threads whose scheduling
 * changes the ordering and so, on hard problems, the iterates (measured: 376-424 iterations and
 * objectives differing in the 4th digit for one request). For bit-identical results set the
 * environment variable SCOTCH_PTHREAD_NUMBER=1 before the first solve; the myoshare programs
 * do. The library itself never touches the environment.
 */
#ifndef MYOSHARE_SOLVE_H
#define MYOSHARE_SOLVE_H

#include "myoshare/problem.h"
#include "myoshare/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** One optimizer iteration, reported through the progress callback. */
struct myo_progress {
    int iteration;    /**< counted across refinement passes, from 0 */
    int pass;         /**< mesh refinement pass, from 0 */
    double objective; /**< current objective, unscaled, with the regularization term */
    double inf_pr;    /**< primal infeasibility */
    double inf_du;    /**< dual infeasibility */
    double elapsed_s; /**< since the solve started */
};

/** Progress callback (SUNDIALS convention): return 0 to go on, non-zero to cancel the solve,
 *  which then ends with outcome MYO_OUTCOME_CANCELLED. */
typedef int (*myo_progress_fn)(const struct myo_progress *progress, void *user);

struct myo_solve_hooks {
    myo_progress_fn progress; /**< may be NULL */
    void *user;
};

/** Solves and verifies. Returns MYO_OK whenever a result was produced, whatever its outcome
 *  (see result->solver.status); MYO_E_INVALID/MYO_E_LIMIT if the problem fails
 *  myo_problem_validate() (the first error is in err), a negative code on a fatal fault.
 *  hooks may be NULL. On error the result holds nothing. */
enum myo_status myo_solve(const struct myo_problem *problem, const struct myo_solve_hooks *hooks,
                          struct myo_result *result, struct myo_error *err);

/** myo_solve(), the optimizer started from start, the result of a solved neighbour (a warm
 *  start: the same muscles, a slightly different load, horizon or parameter). Its states are
 *  carried onto problem's grid in normalised time t / horizon and Ipopt starts from them (a
 *  primal start, its default barrier) instead of from the static strategy. It applies to the
 *  fatigue objective on the collocation's constant hold from a holding start, when start
 *  reached an optimum (optimal or acceptable) and the static strategy holds the load
 *  throughout; otherwise (activation among them: it did not pay), or with start NULL, this is
 *  exactly myo_solve(). Where it applies the optimum reached is in general another local
 *  optimum than myo_solve()'s (measured within -1.2 % .. +0.7 % of it), so a sweep whose rows
 *  must equal the variants solved one by one does not use it (docs/performance.md,
 *  "Sweeps"). start is borrowed for the call. */
enum myo_status myo_solve_from(const struct myo_problem *problem, const struct myo_result *start,
                               const struct myo_solve_hooks *hooks, struct myo_result *result,
                               struct myo_error *err);

/** For programs that run solves, once at start: keeps the memory MUMPS frees and allocates
 *  again at every factorization in the process's heap instead of returning it to the kernel
 *  (glibc; a no-op elsewhere). Measured on the largest benchmark job: the factorizations take
 *  half the time. Changes the whole process, so the library never calls it. */
void myo_host_tune_allocator(void);

/** Gives the heap's free memory back to the kernel; for long-running processes between solves
 *  (myoshared's workers call it after every job), after myo_host_tune_allocator(). */
void myo_host_release_memory(void);

#ifdef __cplusplus
}
#endif
#endif
