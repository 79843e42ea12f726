/* src/core/fourier.h — the paper's transcription: excitations as Fourier series (eq. 12). */
#ifndef MYO_CORE_FOURIER_H
#define MYO_CORE_FOURIER_H

#include "myoshare/result.h"
#include "myoshare/solve.h"

/** Solves a validated problem whose discretization.method is MYO_METHOD_FOURIER and fills
 *  result (see myo_solve() for the contract). */
enum myo_status myo_fourier_run(const struct myo_problem *problem,
                                const struct myo_solve_hooks *hooks, struct myo_result *result,
                                struct myo_error *err);

#endif
