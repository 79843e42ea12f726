/* src/optimize/nlp.h — the one adapter that hands a transcription's NLP (transcribe/nlp.h) to
 * Ipopt.
 *
 * DESIGN: nlp.c is the only file that includes Ipopt's header: it maps the callbacks of a
 * struct myo_nlp, runs IpoptSolve, enforces the deadline and the progress/cancel hook in
 * Ipopt's intermediate callback, and reports how the solve ended. One solve per process at a
 * time (MUMPS).
 */
#ifndef MYO_OPTIMIZE_NLP_H
#define MYO_OPTIMIZE_NLP_H

#include <stdbool.h>

#include "myoshare/result.h"
#include "myoshare/solve.h"
#include "transcribe/nlp.h"

struct myo_nlp_settings {
    double tolerance;
    int max_iterations;
    double deadline_s;     /* absolute, on the clock of myo_nlp_now() */
    double obj_scaling;    /* Ipopt obj_scaling_factor */
    bool derivative_check; /* Ipopt's second-order derivative checker */
    const struct myo_solve_hooks *hooks;
    int pass;             /* reported in progress records */
    int iteration_offset; /* added to reported iteration numbers */
    double start_s;       /* solve start, for elapsed_s */
    bool warm_start;      /* x0 holds a good point: use Ipopt's warm-start options */
    bool near_optimum;    /* x0 is close to the optimum: a monotone barrier from a small mu */
    bool frontal;         /* factorize with frontal.c instead of MUMPS (a chain-like KKT) */
};

struct myo_nlp_report {
    enum myo_outcome outcome;
    int iterations;
    double eval_time_s; /* wall time inside the model's callbacks (f, g, derivatives) */
    double objective;
    double constraint_violation; /* max over rows of the bound violation at x */
    char message[MYO_ERROR_MESSAGE_MAX];
};

/** Monotonic clock in seconds. */
double myo_nlp_now(void);

/** Solves from x (n values, overwritten with the final point). Returns MYO_OK when Ipopt ran
 *  (whatever the outcome, in report), a negative code when it could not be set up. */
enum myo_status myo_nlp_solve(const struct myo_nlp *nlp, const struct myo_nlp_settings *settings,
                              double *x, struct myo_nlp_report *report, struct myo_error *err);

#endif
