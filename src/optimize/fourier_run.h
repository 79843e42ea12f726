/* src/optimize/fourier_run.h — myo_fourier_run(): the paper's method, solved and re-simulated
 * (fourier_run.c; the transcription it solves is transcribe/fourier.h). */
#ifndef MYO_OPTIMIZE_FOURIER_RUN_H
#define MYO_OPTIMIZE_FOURIER_RUN_H

#include "myoshare/result.h"
#include "myoshare/solve.h"

/** Solves a validated problem whose discretization.method is MYO_METHOD_FOURIER and fills
 *  result (see myo_solve() for the contract). */
enum myo_status myo_fourier_run(const struct myo_problem *problem,
                                const struct myo_solve_hooks *hooks, struct myo_result *result,
                                struct myo_error *err);

#endif
