/* src/linalg/frontal.h — a frontal LDL^T factorization of sparse symmetric indefinite matrices.
 *
 * DESIGN: the KKT systems of the collocation transcription are chains: the unknowns of one node
 * couple only to those of the next. Ordered along the chain (Sloan's wavefront order, or
 * reverse Cuthill-McKee when that promises less work), such a matrix is factorized by one
 * small dense front that slides down the chain (Irons' frontal method): each variable enters
 * the front when its row is assembled and leaves it as a 1x1 or 2x2 pivot once it is fully
 * summed and passes the threshold test |pivot| >= u |column|; a variable that fails it waits
 * in the front until it passes. The factor is L D L^T with D block diagonal, so its inertia (the
 * number of negative eigenvalues, which Ipopt needs) is exact by Sylvester's law. With three
 * muscles the front holds 13-19 rows: the work is that of MUMPS's multifrontal method without its
 * per-front overhead, 3x less time per factorization (docs/performance.md). Wide nodes (from
 * about 16 muscles) would make a wide front that costs muscles^3 per node; there the moment
 * rows, which alone tie the muscles' chains together, are found by their degree (hubs) and
 * the chain is cut into windows: each muscle's part of a window is eliminated in a small
 * front of its own, added into the main front, which then eliminates the window's hubs and
 * boundary (frontal.c, hub_order(); a two-level multifrontal method, 4x less work at 30
 * muscles). It does not suit matrices with many dense rows (the Fourier transcription):
 * myo_frontal_analyse() reports the front.
 *
 * The interface follows HSL MA27 (analyse, factor, solve, all state in caller-owned arrays),
 * so that nlp.c can hand it to Ipopt's MA27 slot. No allocation, no I/O, no global state:
 * safe to call from several threads on different arrays.
 */
#ifndef MYO_LINALG_FRONTAL_H
#define MYO_LINALG_FRONTAL_H

#include <stddef.h>

enum myo_frontal_status {
    MYO_FRONTAL_OK = 0,
    MYO_FRONTAL_SINGULAR = 1,       /* a zero pivot: the matrix is singular */
    MYO_FRONTAL_BAD_INDEX = -1,     /* an entry outside 1..n */
    MYO_FRONTAL_NOT_FINITE = -2,    /* a NaN or infinite value */
    MYO_FRONTAL_NEED_INTS = -3,     /* the int array is too small: see need_ints */
    MYO_FRONTAL_NEED_DOUBLES = -4,  /* the double array is too small: see need_doubles */
    MYO_FRONTAL_FRONT_TOO_BIG = -5, /* the front would exceed MYO_FRONTAL_MAX_FRONT */
};

/** The largest front the factorization accepts (its dense front is this squared). */
#define MYO_FRONTAL_MAX_FRONT 4096

struct myo_frontal_info {
    enum myo_frontal_status status;
    int negative_eigenvalues;
    int max_front;       /* the largest front (after analysis: without delayed pivots) */
    int delayed;         /* steps after which a fully summed variable had to wait */
    int two_by_two;      /* 2x2 pivots */
    size_t factor_size;  /* entries of L */
    double ops;          /* multiply-adds of the Schur updates over the pivots' nonzero rows */
    size_t need_ints;    /* the length of the int array a factorization needs */
    size_t need_doubles; /* the length of the double array a factorization needs */
};

/** The length of keep: 3 n ints. */
#define MYO_FRONTAL_KEEP(n) (3 * (size_t)(n))

/** The length of the analysis workspace, in ints. */
size_t myo_frontal_analyse_work(int n, int nz);

/** Orders the n x n matrix with nz entries (irn[k], icn[k]), 1-based, in either triangle,
 *  duplicates allowed, and computes its front without delays. keep (MYO_FRONTAL_KEEP(n)) is
 *  written and must be handed unchanged to the factorization; work has
 *  myo_frontal_analyse_work(n, nz) ints. Sets info->status, max_front, factor_size and
 *  need_ints/need_doubles for the first factorization. */
void myo_frontal_analyse(int n, int nz, const int *irn, const int *icn, int *keep, int *work,
                         struct myo_frontal_info *info);

/** Factorizes the matrix with the structure given to myo_frontal_analyse() and the values
 *  a[0..nz); a (la doubles) and iw (liw ints) then hold the factor. pivot_tolerance is u
 *  (at most 0.5). keep is updated: it remembers a front grown by delayed pivots, and after a
 *  factorization that ends MYO_FRONTAL_OK the order its pivots were taken in, which the next
 *  factorization follows (a KKT system's constraint rows, whose diagonal is zero until a
 *  coupled variable is eliminated, then come after it and do not wait again). On
 *  MYO_FRONTAL_NEED_* need_ints and need_doubles say how much is needed; the values are then
 *  lost and must be given again (as with MA27). */
void myo_frontal_factor(int n, int nz, const int *irn, const int *icn, double *a, size_t la,
                        int *iw, size_t liw, int *keep, double pivot_tolerance,
                        struct myo_frontal_info *info);

/** Solves A x = rhs in place with the factor in a and iw. */
void myo_frontal_solve(int n, const double *a, const int *iw, double *rhs);

#endif
