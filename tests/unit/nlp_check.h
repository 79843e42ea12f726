/* tests/unit/nlp_check.h — a transcription's first and second derivatives against central
 * finite differences, shared by the collocation and Fourier unit tests (uses check.h). */
#ifndef MYO_TEST_NLP_CHECK_H
#define MYO_TEST_NLP_CHECK_H

#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "transcribe/nlp.h"

/* At x (n values) with multipliers lam (m values) and objective factor sigma: the gradient
 * against differences of f, the Jacobian (structure in range, values) against differences of
 * g, and the lower-triangle Hessian of L = sigma f + lam^T g against differences of the
 * analytic gradient of L. Absolute tolerances grad_abs and jac_abs; the Hessian's absolute
 * tolerance is hess_abs plus 1e-7 of its largest entry; relative tolerances 1e-6 and 1e-5. */
static void check_nlp_derivatives(const struct myo_nlp *nlp, const double *x, const double *lam,
                                  double sigma, double grad_abs, double jac_abs, double hess_abs)
{
    int n = nlp->n, m = nlp->m;
    const double h = 1e-6;
    double *xp = malloc(sizeof(double) * n), *grad = malloc(sizeof(double) * n);
    double *g1 = malloc(sizeof(double) * m), *g2 = malloc(sizeof(double) * m);
    int *jr = malloc(sizeof(int) * nlp->nnz_jac), *jc = malloc(sizeof(int) * nlp->nnz_jac);
    double *jv = malloc(sizeof(double) * nlp->nnz_jac);
    int *hr = malloc(sizeof(int) * nlp->nnz_hess), *hc = malloc(sizeof(int) * nlp->nnz_hess);
    double *hv = malloc(sizeof(double) * nlp->nnz_hess);
    double *dense_j = calloc((size_t)n * m, sizeof(double));
    double *dense_h = calloc((size_t)n * n, sizeof(double));
    double *gl_p = malloc(sizeof(double) * n), *gl_m = malloc(sizeof(double) * n);

    nlp->eval_grad_f(nlp->self, x, grad);
    for (int j = 0; j < n; j++) {
        double fp, fm;
        memcpy(xp, x, sizeof(double) * n);
        xp[j] = x[j] + h;
        nlp->eval_f(nlp->self, xp, &fp);
        xp[j] = x[j] - h;
        nlp->eval_f(nlp->self, xp, &fm);
        CHECK_CLOSE(grad[j], (fp - fm) / (2 * h), grad_abs, 1e-6);
    }

    nlp->jac_structure(nlp->self, jr, jc);
    nlp->jac_values(nlp->self, x, jv);
    for (int e = 0; e < nlp->nnz_jac; e++) {
        CHECK(jr[e] >= 0 && jr[e] < m && jc[e] >= 0 && jc[e] < n);
        dense_j[(size_t)jr[e] * n + jc[e]] += jv[e];
    }
    for (int j = 0; j < n; j++) {
        memcpy(xp, x, sizeof(double) * n);
        xp[j] = x[j] + h;
        nlp->eval_g(nlp->self, xp, g1);
        xp[j] = x[j] - h;
        nlp->eval_g(nlp->self, xp, g2);
        for (int r = 0; r < m; r++)
            CHECK_CLOSE(dense_j[(size_t)r * n + j], (g1[r] - g2[r]) / (2 * h), jac_abs, 1e-6);
    }

    nlp->hess_structure(nlp->self, hr, hc);
    nlp->hess_values(nlp->self, x, sigma, lam, hv);
    for (int e = 0; e < nlp->nnz_hess; e++) {
        CHECK(hr[e] >= hc[e]); /* lower triangle */
        CHECK(hr[e] < n && hc[e] >= 0);
        dense_h[(size_t)hr[e] * n + hc[e]] += hv[e];
        if (hr[e] != hc[e])
            dense_h[(size_t)hc[e] * n + hr[e]] += hv[e];
    }
    double hmax = 0.0;
    for (size_t e = 0; e < (size_t)n * n; e++)
        hmax = fmax(hmax, fabs(dense_h[e]));
    CHECK(hmax > 0.0); /* a Hessian of zeros would pass trivially */
    for (int j = 0; j < n; j++) {
        for (int side = 0; side < 2; side++) {
            double *gl = side == 0 ? gl_p : gl_m;
            memcpy(xp, x, sizeof(double) * n);
            xp[j] = x[j] + (side == 0 ? h : -h);
            nlp->eval_grad_f(nlp->self, xp, gl);
            for (int q = 0; q < n; q++)
                gl[q] *= sigma;
            nlp->jac_values(nlp->self, xp, jv);
            for (int e = 0; e < nlp->nnz_jac; e++)
                gl[jc[e]] += lam[jr[e]] * jv[e];
        }
        for (int q = 0; q < n; q++)
            CHECK_CLOSE(dense_h[(size_t)q * n + j], (gl_p[q] - gl_m[q]) / (2 * h),
                        hess_abs + 1e-7 * hmax, 1e-5);
    }
    free(xp), free(grad), free(g1), free(g2), free(gl_p), free(gl_m);
    free(jr), free(jc), free(jv), free(hr), free(hc), free(hv), free(dense_j), free(dense_h);
}

#endif
