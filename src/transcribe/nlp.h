/* src/transcribe/nlp.h — a transcription as a plain NLP: what it fills in, what the optimizer
 * consumes.
 *
 * DESIGN: a transcription (collocation.c, fourier.c) fills a struct myo_nlp with its dimensions
 * and callbacks; it knows nothing of Ipopt, which only the adapter above it sees
 * (src/optimize/nlp.h). Callbacks follow the SUNDIALS convention (0 ok, > 0 recoverable, < 0
 * fatal) and must not allocate: everything they need is sized when the transcription is built.
 * self is the transcription's; the solver borrows it for the duration of a solve.
 */
#ifndef MYO_TRANSCRIBE_NLP_H
#define MYO_TRANSCRIBE_NLP_H

struct myo_nlp {
    int n;        /* variables */
    int m;        /* constraints */
    int nnz_jac;  /* constraint Jacobian nonzeros */
    int nnz_hess; /* lower-triangle Hessian-of-the-Lagrangian nonzeros */
    void *self;
    int (*bounds)(void *self, double *x_l, double *x_u, double *g_l, double *g_u);
    int (*eval_f)(void *self, const double *x, double *f);
    int (*eval_grad_f)(void *self, const double *x, double *grad);
    int (*eval_g)(void *self, const double *x, double *g);
    int (*jac_structure)(void *self, int *row, int *col);
    int (*jac_values)(void *self, const double *x, double *values);
    int (*hess_structure)(void *self, int *row, int *col);
    int (*hess_values)(void *self, const double *x, double obj_factor, const double *lambda,
                       double *values);
};

#endif
