/* tests/unit/test_frontal.c — the frontal LDL^T factorization (src/linalg/frontal.c) against an
 * independent dense reference: the inertia against the eigenvalues of a cyclic Jacobi
 * iteration, the solution against the residual of the original matrix, on KKT chains like the
 * collocation's (zero diagonal on the constraint rows, so pivots must wait or pair), random
 * indefinite band matrices, and the edge cases of the MA27-style protocol: arrays too small,
 * a front grown by delayed pivots, singular matrices, bad indices, NaN. Every matrix that
 * factorizes is factorized a second time in the pivot order the first took (as Ipopt's next
 * factorization does). */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "linalg/frontal.h"

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)((*s >> 8) & 0xffff) / 65536.0 * 2.0 - 1.0; /* [-1, 1) */
}

struct triplets {
    int n, nz, cap;
    int *irn, *icn;
    double *val;
};

static void push(struct triplets *t, int i, int j, double v)
{
    if (t->nz == t->cap) {
        t->cap = t->cap ? 2 * t->cap : 64;
        t->irn = realloc(t->irn, sizeof(int) * (size_t)t->cap);
        t->icn = realloc(t->icn, sizeof(int) * (size_t)t->cap);
        t->val = realloc(t->val, sizeof(double) * (size_t)t->cap);
    }
    t->irn[t->nz] = i + 1;
    t->icn[t->nz] = j + 1;
    t->val[t->nz] = v;
    t->nz++;
}

static void release(struct triplets *t)
{
    free(t->irn);
    free(t->icn);
    free(t->val);
    memset(t, 0, sizeof *t);
}

static double *dense(const struct triplets *t)
{
    double *a = calloc((size_t)t->n * (size_t)t->n, sizeof(double));
    for (int k = 0; k < t->nz; k++) {
        int i = t->irn[k] - 1, j = t->icn[k] - 1;
        a[(size_t)i * t->n + j] += t->val[k];
        if (i != j)
            a[(size_t)j * t->n + i] += t->val[k];
    }
    return a;
}

/* the number of negative and of (relatively) zero eigenvalues by cyclic Jacobi rotations */
static void jacobi_inertia(const struct triplets *t, int *negative, int *zero)
{
    int n = t->n;
    double *a = dense(t);
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                if (i != j)
                    off += a[i * n + j] * a[i * n + j];
                else
                    diag += a[i * n + i] * a[i * n + i];
        if (off <= 1e-30 * diag)
            break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (fabs(apq) < 1e-300)
                    continue;
                double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                double tt = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(tt * tt + 1.0), s = tt * c;
                for (int k = 0; k < n; k++) { /* columns p, q */
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) { /* rows p, q */
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
    }
    double big = 0.0;
    for (int i = 0; i < n; i++)
        big = fmax(big, fabs(a[i * n + i]));
    *negative = *zero = 0;
    for (int i = 0; i < n; i++) {
        if (fabs(a[i * n + i]) <= 1e-12 * big)
            (*zero)++;
        else if (a[i * n + i] < 0)
            (*negative)++;
    }
    free(a);
}

struct run {
    struct myo_frontal_info info;
    struct myo_frontal_info again; /* a second factorization, in the order the first took */
    int retries;                   /* factorizations that asked for more room */
    int grown;                     /* of those, the ones whose front capacity grew */
    double resid; /* max |A x - b| / (|A| |x| + |b|), the worse of the two factorizations */
};

/* max |A x - b| / (|A| |x| + |b|) for the factor in a, iw and a fixed random b */
static double residual(const struct triplets *t, const double *a, const int *iw)
{
    int n = t->n;
    double *b = malloc(sizeof(double) * (size_t)n), *x = malloc(sizeof(double) * (size_t)n);
    unsigned seed = 99;
    for (int i = 0; i < n; i++)
        x[i] = b[i] = rnd(&seed);
    myo_frontal_solve(n, a, iw, x);
    double *ax = calloc((size_t)n, sizeof(double));
    double amax = 0.0, xmax = 0.0, bmax = 0.0;
    for (int k = 0; k < t->nz; k++) {
        int i = t->irn[k] - 1, j = t->icn[k] - 1;
        ax[i] += t->val[k] * x[j];
        if (i != j)
            ax[j] += t->val[k] * x[i];
        amax = fmax(amax, fabs(t->val[k]));
    }
    double rmax = 0.0;
    for (int i = 0; i < n; i++) {
        rmax = fmax(rmax, fabs(ax[i] - b[i]));
        xmax = fmax(xmax, fabs(x[i]));
        bmax = fmax(bmax, fabs(b[i]));
    }
    free(b);
    free(x);
    free(ax);
    return rmax / (amax * xmax + bmax);
}

/* keep's order is a permutation of 0..n-1 and its second part the inverse */
static bool is_order(const int *keep, int n)
{
    char *seen = calloc((size_t)n, 1);
    bool ok = true;
    for (int j = 0; j < n && ok; j++) {
        int v = keep[j];
        ok = v >= 0 && v < n && !seen[v] && keep[n + v] == j;
        if (ok)
            seen[v] = 1;
    }
    free(seen);
    return ok;
}

/* analyse, then factorize with arrays of the given fraction of what the analysis asked for,
 * growing them as the factorization asks (as Ipopt does), then solve A x = b */
static struct run factor_and_solve_cap(const struct triplets *t, double u, double room, int cap0)
{
    struct run r = {0};
    int n = t->n, nz = t->nz;
    int *keep = malloc(sizeof(int) * MYO_FRONTAL_KEEP(n));
    int *work = malloc(sizeof(int) * myo_frontal_analyse_work(n, nz));
    myo_frontal_analyse(n, nz, t->irn, t->icn, keep, work, &r.info);
    free(work);
    if (r.info.status != MYO_FRONTAL_OK) {
        free(keep);
        return r;
    }
    if (cap0 > 0)
        keep[2 * n] = cap0; /* the front capacity (frontal.c) */
    size_t la = (size_t)(room * (double)r.info.need_doubles) + 1;
    size_t liw = (size_t)(room * (double)r.info.need_ints) + 1;
    double *a = NULL;
    int *iw = NULL;
    for (;;) {
        a = realloc(a, sizeof(double) * (la > (size_t)nz ? la : (size_t)nz));
        iw = realloc(iw, sizeof(int) * liw);
        memcpy(a, t->val, sizeof(double) * (size_t)nz);
        int cap = keep[2 * n];
        myo_frontal_factor(n, nz, t->irn, t->icn, a, la, iw, liw, keep, u, &r.info);
        if (r.info.status != MYO_FRONTAL_NEED_INTS && r.info.status != MYO_FRONTAL_NEED_DOUBLES)
            break;
        r.retries++;
        r.grown += keep[2 * n] > cap;
        CHECK(r.info.need_doubles > la || r.info.need_ints > liw || keep[2 * n] > cap);
        if (r.retries > 10)
            break;
        la = r.info.need_doubles > la ? r.info.need_doubles : la;
        liw = r.info.need_ints > liw ? r.info.need_ints : liw;
    }
    if (r.info.status == MYO_FRONTAL_OK) {
        r.resid = residual(t, a, iw);
        /* again, in the order this factorization took its pivots in (kept in keep): the same
         * inertia, a front no wider, and only the waits that a 2x2 pivot's first column
         * makes (it fails alone again) */
        CHECK(is_order(keep, n));
        memcpy(a, t->val, sizeof(double) * (size_t)nz);
        myo_frontal_factor(n, nz, t->irn, t->icn, a, la, iw, liw, keep, u, &r.again);
        CHECK(r.again.status == MYO_FRONTAL_OK);
        if (r.again.status == MYO_FRONTAL_OK) {
            CHECK(r.again.negative_eigenvalues == r.info.negative_eigenvalues);
            CHECK(r.again.max_front <= r.info.max_front);
            double again = residual(t, a, iw);
            r.resid = again > r.resid ? again : r.resid;
        }
    }
    free(a);
    free(iw);
    free(keep);
    return r;
}

static struct run factor_and_solve(const struct triplets *t, double u, double room)
{
    return factor_and_solve_cap(t, u, room, 0);
}

/* A chain of nodes like the collocation's KKT system: nx primal unknowns per node with a
 * random symmetric Hessian block (indefinite when shift < 0) plus a barrier-like diagonal,
 * nc constraint rows per interval coupling node k to k + 1, zero diagonal on those rows
 * (plus -delta_c when given). The constraint rows come first in every node, so that their
 * pivots must wait for the primal ones. With upper set, the entries go in the other triangle;
 * with dup, every diagonal entry is split in two. */
static void kkt_chain(struct triplets *t, int nodes, int nx, int nc, double shift, double delta_c,
                      bool upper, bool dup, unsigned seed)
{
    memset(t, 0, sizeof *t);
    int per = nx + nc;
    t->n = nodes * per - nc; /* the last node has no interval after it */
    for (int k = 0; k < nodes; k++) {
        /* rows: nc constraints, then nx primal; the last node only nx primal */
        int base = k * per, x0 = k + 1 < nodes ? base + nc : base;
        for (int i = 0; i < nx; i++) {
            double d = 2.0 + shift + rnd(&seed);
            if (dup) {
                push(t, x0 + i, x0 + i, 0.5 * d);
                push(t, x0 + i, x0 + i, 0.5 * d);
            } else {
                push(t, x0 + i, x0 + i, d);
            }
            for (int j = 0; j < i; j++)
                if (rnd(&seed) > 0.2) {
                    double v = 0.8 * rnd(&seed);
                    upper ? push(t, x0 + j, x0 + i, v) : push(t, x0 + i, x0 + j, v);
                }
        }
        if (k + 1 == nodes)
            continue; /* no interval after the last node */
        for (int c = 0; c < nc; c++) {
            int row = base + c;
            if (delta_c != 0.0)
                push(t, row, row, -delta_c);
            /* dynamics-like: -I on this node's state c, +I plus noise on the next node's */
            int xn = k + 2 < nodes ? (k + 1) * per + nc : (k + 1) * per;
            push(t, row, x0 + (c % nx), -1.0 + 0.1 * rnd(&seed));
            push(t, row, xn + (c % nx), 1.0 + 0.1 * rnd(&seed));
            for (int i = 0; i < nx; i++)
                if (rnd(&seed) > 0.5)
                    push(t, row, x0 + i, 0.3 * rnd(&seed));
        }
    }
}

/* returns the number of zero eigenvalues */
static int check_against_jacobi(const struct triplets *t, double u, double room, const char *what)
{
    int neg, zero;
    jacobi_inertia(t, &neg, &zero);
    struct run r = factor_and_solve(t, u, room);
    if (zero > 0) {
        CHECK(r.info.status == MYO_FRONTAL_SINGULAR);
        return zero;
    }
    if (r.info.status != MYO_FRONTAL_OK || r.info.negative_eigenvalues != neg || !(r.resid < 1e-11))
        fprintf(stderr, "%s: status %d, %d negative (Jacobi %d), residual %.2e\n", what,
                (int)r.info.status, r.info.negative_eigenvalues, neg, r.resid);
    CHECK(r.info.status == MYO_FRONTAL_OK);
    CHECK(r.info.negative_eigenvalues == neg);
    CHECK(r.resid < 1e-11);
    return 0;
}

static void test_kkt_chains(void)
{
    int with_2x2 = 0, with_delays = 0, waits_again = 0, twos = 0;
    for (int trial = 0; trial < 24; trial++) {
        struct triplets t;
        int nodes = 3 + trial % 7, nx = 2 + trial % 4, nc = 1 + trial % 3;
        if (nc > nx)
            nc = nx;
        double shift = trial % 3 == 0 ? -2.5 : 0.0; /* indefinite Hessian blocks */
        double u = trial % 4 == 0 ? 0.5 : (trial % 4 == 1 ? 1e-8 : 0.1);
        kkt_chain(&t, nodes, nx, nc, shift, trial % 5 == 0 ? 1e-8 : 0.0, trial % 2 == 1,
                  trial % 3 == 1, 1000u + (unsigned)trial);
        char what[64];
        snprintf(what, sizeof what, "kkt chain %d", trial);
        CHECK(check_against_jacobi(&t, u, 1.0, what) == 0); /* these are regular */
        struct run r = factor_and_solve(&t, u, 1.0);
        with_2x2 += r.info.two_by_two > 0;
        with_delays += r.info.delayed > 0;
        waits_again += r.again.delayed;
        twos += r.info.two_by_two;
        release(&t);
    }
    /* what waited once does not wait again, but for the first columns of 2x2 pivots */
    printf("kkt chains: %d with waiting pivots, %d waits in the second factorizations, %d 2x2 "
           "pivots\n",
           with_delays, waits_again, twos);
    CHECK(waits_again <= twos);
    /* the tests above went through both kinds of pivot and through waiting */
    CHECK(with_2x2 > 0);
    CHECK(with_delays > 0);
}

/* random symmetric band matrices with random signs: indefinite without KKT structure */
static void test_random_band(void)
{
    for (int trial = 0; trial < 12; trial++) {
        struct triplets t = {0};
        unsigned seed = 500u + (unsigned)trial;
        t.n = 10 + 5 * trial;
        int band = 1 + trial % 5;
        for (int i = 0; i < t.n; i++) {
            push(&t, i, i, trial % 2 ? 3.0 * rnd(&seed) : 0.0);
            for (int j = i + 1; j <= i + band && j < t.n; j++)
                if (rnd(&seed) > -0.4)
                    push(&t, j, i, rnd(&seed));
        }
        char what[64];
        snprintf(what, sizeof what, "random band %d", trial);
        check_against_jacobi(&t, trial % 3 == 0 ? 0.5 : 1e-6, 1.0, what);
        release(&t);
    }
}

/* arrays far too small: the factorization asks for what it needs, and then succeeds */
static void test_room(void)
{
    struct triplets t;
    kkt_chain(&t, 12, 4, 2, 0.0, 0.0, false, false, 7u);
    struct run small = factor_and_solve(&t, 1e-8, 0.05);
    CHECK(small.info.status == MYO_FRONTAL_OK);
    CHECK(small.retries >= 1 && small.retries <= 3);
    CHECK(small.resid < 1e-11);
    struct run enough = factor_and_solve(&t, 1e-8, 1.0);
    CHECK(enough.info.status == MYO_FRONTAL_OK && enough.retries == 0);
    release(&t);

    /* a front capacity below what the matrix needs (as when delayed pivots grow the front
     * past what the analysis planned): the factorization grows it, remembers it in keep, and
     * asks for the room */
    kkt_chain(&t, 40, 6, 6, -2.5, 0.0, false, false, 30u);
    struct run r = factor_and_solve_cap(&t, 0.5, 1.0, 2);
    CHECK(r.info.status == MYO_FRONTAL_OK && r.resid < 1e-11);
    CHECK(r.grown >= 3); /* 2 -> 4 -> 8 -> 16 at least */
    release(&t);
}

static void test_singular_and_bad_input(void)
{
    /* a variable with no entries at all */
    struct triplets t = {0};
    t.n = 4;
    push(&t, 0, 0, 1.0);
    push(&t, 1, 0, 2.0);
    push(&t, 3, 3, -1.0);
    CHECK(factor_and_solve(&t, 1e-8, 1.0).info.status == MYO_FRONTAL_SINGULAR);
    release(&t);

    /* a KKT chain with one constraint row all zero (a missing Jacobian row) */
    kkt_chain(&t, 5, 3, 2, 0.0, 0.0, false, false, 3u);
    int zeroed = 0;
    for (int k = 0; k < t.nz; k++)
        if (t.irn[k] == 2) { /* the second constraint row of the first node */
            t.val[k] = 0.0;
            zeroed++;
        }
    CHECK(zeroed >= 2);
    CHECK(factor_and_solve(&t, 1e-8, 1.0).info.status == MYO_FRONTAL_SINGULAR);
    release(&t);

    /* one 1x1 and one 2x2 system, indefinite */
    t.n = 1;
    push(&t, 0, 0, -4.0);
    struct run r = factor_and_solve(&t, 1e-8, 1.0);
    CHECK(r.info.status == MYO_FRONTAL_OK && r.info.negative_eigenvalues == 1 && r.resid < 1e-15);
    release(&t);
    t.n = 2;
    push(&t, 1, 0, 3.0); /* [[0 3] [3 0]]: no 1x1 pivot at all */
    r = factor_and_solve(&t, 1e-8, 1.0);
    CHECK(r.info.status == MYO_FRONTAL_OK && r.info.negative_eigenvalues == 1);
    CHECK(r.info.two_by_two == 1 && r.resid < 1e-15);
    release(&t);

    /* two chains in one matrix (two connected components) */
    struct triplets a, b;
    kkt_chain(&a, 4, 3, 2, -2.5, 0.0, false, false, 11u);
    kkt_chain(&b, 5, 2, 1, 0.0, 0.0, true, false, 12u);
    for (int k = 0; k < b.nz; k++)
        push(&a, b.irn[k] - 1 + a.n, b.icn[k] - 1 + a.n, b.val[k]);
    a.n += b.n;
    CHECK(check_against_jacobi(&a, 1e-8, 1.0, "two components") == 0);
    release(&a);
    release(&b);

    /* an index out of range; a NaN */
    kkt_chain(&t, 3, 2, 1, 0.0, 0.0, false, false, 5u);
    t.irn[2] = t.n + 1;
    CHECK(factor_and_solve(&t, 1e-8, 1.0).info.status == MYO_FRONTAL_BAD_INDEX);
    t.irn[2] = 0;
    CHECK(factor_and_solve(&t, 1e-8, 1.0).info.status == MYO_FRONTAL_BAD_INDEX);
    release(&t);
    kkt_chain(&t, 3, 2, 1, 0.0, 0.0, false, false, 5u);
    t.val[3] = NAN;
    CHECK(factor_and_solve(&t, 1e-8, 1.0).info.status == MYO_FRONTAL_NOT_FINITE);
    release(&t);
}

/* The order of a long chain keeps the front at the width of about two nodes, whatever the
 * length: the analysis is what makes the factorization linear in the intervals. */
static void test_front_stays_narrow(void)
{
    struct triplets t;
    int fronts[2];
    for (int k = 0; k < 2; k++) {
        kkt_chain(&t, k == 0 ? 50 : 2000, 9, 8, 0.0, 0.0, false, false, 77u);
        int *keep = malloc(sizeof(int) * MYO_FRONTAL_KEEP(t.n));
        int *work = malloc(sizeof(int) * myo_frontal_analyse_work(t.n, t.nz));
        struct myo_frontal_info info;
        myo_frontal_analyse(t.n, t.nz, t.irn, t.icn, keep, work, &info);
        CHECK(info.status == MYO_FRONTAL_OK);
        fronts[k] = info.max_front;
        CHECK(is_order(keep, t.n));
        free(keep);
        free(work);
        release(&t);
    }
    printf("front: %d at 50 nodes, %d at 2000 nodes (17 unknowns per node)\n", fronts[0],
           fronts[1]);
    CHECK(fronts[1] <= fronts[0] + 2);
    CHECK(fronts[1] <= 3 * 17);
}

/* The free-time transcription (objective endurance) adds one unknown, the final time, to
 * every constraint row: an arrowhead on the chain. A search over the whole graph then finds
 * every node two steps from every other, and the front took in the whole chain (measured: 5
 * muscles, 300 intervals, 104 iterations 33.7 s against MUMPS's 2.0 s). Ordered last, the
 * dense unknown widens the front by one, and the factorization stays exact. */
static void add_arrow(struct triplets *t, int nodes, int nx, int nc, unsigned seed)
{
    int per = nx + nc, T = t->n++;
    push(t, T, T, 1.5);
    for (int k = 0; k + 1 < nodes; k++)
        for (int c = 0; c < nc; c++)
            push(t, k * per + c, T, 0.2 + 0.1 * rnd(&seed));
}

static void test_dense_row(void)
{
    struct triplets t;
    int fronts[2];
    for (int k = 0; k < 2; k++) {
        kkt_chain(&t, 2000, 9, 8, 0.0, 0.0, false, false, 77u);
        if (k == 1)
            add_arrow(&t, 2000, 9, 8, 5u);
        int *keep = malloc(sizeof(int) * MYO_FRONTAL_KEEP(t.n));
        int *work = malloc(sizeof(int) * myo_frontal_analyse_work(t.n, t.nz));
        struct myo_frontal_info info;
        myo_frontal_analyse(t.n, t.nz, t.irn, t.icn, keep, work, &info);
        CHECK(info.status == MYO_FRONTAL_OK && is_order(keep, t.n));
        fronts[k] = info.max_front;
        free(keep);
        free(work);
        struct run r = factor_and_solve(&t, 0.1, 1.0);
        CHECK(r.info.status == MYO_FRONTAL_OK && r.resid < 1e-10);
        release(&t);
    }
    printf("front: %d on the chain, %d with a dense row and column (2000 nodes)\n", fronts[0],
           fronts[1]);
    CHECK(fronts[1] <= fronts[0] + 1);
    /* small enough for the dense eigenvalue count: the inertia is exact */
    for (int trial = 0; trial < 6; trial++) {
        kkt_chain(&t, 4 + trial, 3 + trial % 3, 2, trial % 2 ? -2.5 : 0.0, 0.0, trial % 2 == 0,
                  false, 900u + (unsigned)trial);
        add_arrow(&t, 4 + trial, 3 + trial % 3, 2, 31u + (unsigned)trial);
        CHECK(check_against_jacobi(&t, 0.1, 1.0, "arrowhead chain") == 0);
        release(&t);
    }
}

/* Many muscles' chains coupled by one row per node (a hub, as the moment rows of the
 * collocation): the analysis takes the hub order (frontal.c, hub_order()) and the
 * factorization its child fronts. The Hessian blocks are positive definite and the
 * constraints' Jacobian has full row rank, so the inertia is known without an eigenvalue
 * count: exactly one negative eigenvalue per constraint row (the KKT matrix's inertia is the
 * Hessian's on the null space plus one pair per row). Variables of node k, muscle i: x0, x1;
 * a dynamics row per muscle and interval, -x0(k) + x0(k + 1) + c x1(k); the hub of node k
 * sums every muscle's x0 and x1. */
static void hub_chain(struct triplets *t, int muscles, int nodes, bool upper, unsigned seed)
{
    memset(t, 0, sizeof *t);
    /* per node: muscles x (x0, x1, dynamics row), then the hub; no dynamics at the last */
    int per = 3 * muscles + 1;
    t->n = nodes * per - muscles;
    for (int k = 0; k < nodes; k++) {
        int base = k * per, hub = k + 1 < nodes ? base + 3 * muscles : base + 2 * muscles;
        for (int i = 0; i < muscles; i++) {
            int x0 = k + 1 < nodes ? base + 3 * i : base + 2 * i, x1 = x0 + 1;
            push(t, x0, x0, 2.0 + rnd(&seed));
            push(t, x1, x1, 2.0 + rnd(&seed));
            upper ? push(t, x0, x1, 0.5 * rnd(&seed)) : push(t, x1, x0, 0.5 * rnd(&seed));
            upper ? push(t, x0, hub, 0.6 + 0.3 * rnd(&seed))
                  : push(t, hub, x0, 0.6 + 0.3 * rnd(&seed));
            push(t, hub, x1, 0.3 * rnd(&seed));
            if (k + 1 == nodes)
                continue;
            int row = x0 + 2, next = k + 2 < nodes ? (k + 1) * per + 3 * i : (k + 1) * per + 2 * i;
            push(t, row, row, 0.0);
            push(t, row, x0, -1.0 + 0.1 * rnd(&seed));
            push(t, row, next, 1.0 + 0.1 * rnd(&seed));
            upper ? push(t, x1, row, 0.3 * rnd(&seed)) : push(t, row, x1, 0.3 * rnd(&seed));
        }
        push(t, hub, hub, 0.0);
    }
}

static void test_hub_order(void)
{
    /* with fewer than 16 muscles the order along the grid stays (as cheap there) */
    struct triplets few;
    hub_chain(&few, 12, 90, false, 17u);
    int *keep12 = malloc(sizeof(int) * MYO_FRONTAL_KEEP(few.n));
    int *work12 = malloc(sizeof(int) * myo_frontal_analyse_work(few.n, few.nz));
    struct myo_frontal_info info12;
    myo_frontal_analyse(few.n, few.nz, few.irn, few.icn, keep12, work12, &info12);
    CHECK(info12.status == MYO_FRONTAL_OK && keep12[2 * few.n + 1] == 0);
    free(keep12);
    free(work12);
    release(&few);
    for (int trial = 0; trial < 4; trial++) {
        struct triplets t;
        int muscles = 16 + 4 * (trial % 2), nodes = 70 + 17 * trial;
        hub_chain(&t, muscles, nodes, trial % 2 == 1, 300u + (unsigned)trial);
        int rows = (nodes - 1) * muscles + nodes;
        int *keep = malloc(sizeof(int) * MYO_FRONTAL_KEEP(t.n));
        int *work = malloc(sizeof(int) * myo_frontal_analyse_work(t.n, t.nz));
        struct myo_frontal_info info;
        myo_frontal_analyse(t.n, t.nz, t.irn, t.icn, keep, work, &info);
        CHECK(info.status == MYO_FRONTAL_OK && is_order(keep, t.n));
        CHECK(keep[2 * t.n + 1] > 0); /* the hub order (its hub degree), frontal.c */
        free(keep);
        free(work);
        struct run r = factor_and_solve(&t, trial < 2 ? 1e-8 : 0.1, trial == 3 ? 0.01 : 1.0);
        if (r.info.status != MYO_FRONTAL_OK || r.info.negative_eigenvalues != rows ||
            r.again.negative_eigenvalues != rows || !(r.resid < 1e-11))
            fprintf(stderr, "hub chain %d: status %d, %d / %d negative (want %d), residual %.2e\n",
                    trial, (int)r.info.status, r.info.negative_eigenvalues,
                    r.again.negative_eigenvalues, rows, r.resid);
        CHECK(r.info.status == MYO_FRONTAL_OK);
        CHECK(r.info.negative_eigenvalues == rows);
        CHECK(r.again.negative_eigenvalues == rows);
        CHECK(r.resid < 1e-11);
        release(&t);
    }
}

/* info.ops counts the Schur updates' multiply-adds over the pivots' nonzero rows: a pivot with
 * r of them updates r (r + 1) / 2 entries of the lower triangle. A tridiagonal matrix has one
 * below every pivot but the last (n - 1 in all, whatever the order along the chain); a dense
 * one, in any order, n - 1 - j below the j-th: sum_j (n - 1 - j)(n - j) / 2 = (n^3 - n) / 6. */
static void test_ops(void)
{
    struct triplets t = {0};
    t.n = 200;
    for (int i = 0; i < t.n; i++) {
        push(&t, i, i, 4.0);
        if (i + 1 < t.n)
            push(&t, i + 1, i, 1.0);
    }
    struct run r = factor_and_solve(&t, 0.1, 1.0);
    CHECK(r.info.status == MYO_FRONTAL_OK && r.info.two_by_two == 0);
    CHECK(r.info.ops == (double)(t.n - 1));
    release(&t);
    memset(&t, 0, sizeof t);
    t.n = 30;
    unsigned seed = 41u;
    for (int i = 0; i < t.n; i++) {
        push(&t, i, i, 40.0 + rnd(&seed)); /* diagonally dominant: 1x1 pivots, none waits */
        for (int j = 0; j < i; j++)
            push(&t, i, j, 0.5 + 0.25 * rnd(&seed));
    }
    r = factor_and_solve(&t, 0.1, 1.0);
    CHECK(r.info.status == MYO_FRONTAL_OK && r.info.two_by_two == 0);
    CHECK(r.info.ops == (double)(t.n * t.n * t.n - t.n) / 6.0);
    release(&t);
}

int main(void)
{
    test_ops();
    test_hub_order();
    test_kkt_chains();
    test_random_band();
    test_room();
    test_singular_and_bad_input();
    test_front_stays_narrow();
    test_dense_row();
    CHECK_DONE();
}
