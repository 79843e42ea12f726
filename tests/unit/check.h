/* tests/unit/check.h — a minimal assertion kit for the unit tests (exit 1 on any failure). */
#ifndef MYO_TEST_CHECK_H
#define MYO_TEST_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static int check_failures;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);               \
            check_failures++;                                                                      \
        }                                                                                          \
    } while (0)

/* |a - b| <= tol_abs + tol_rel |b| */
#define CHECK_CLOSE(a, b, tol_abs, tol_rel)                                                        \
    do {                                                                                           \
        double check_a_ = (a), check_b_ = (b);                                                     \
        if (!(fabs(check_a_ - check_b_) <= (tol_abs) + (tol_rel)*fabs(check_b_))) {                \
            fprintf(stderr, "%s:%d: CHECK_CLOSE failed: %s = %.17g, %s = %.17g (diff %.3g)\n",     \
                    __FILE__, __LINE__, #a, check_a_, #b, check_b_, check_a_ - check_b_);          \
            check_failures++;                                                                      \
        }                                                                                          \
    } while (0)

/* The valgrind test setup (meson.build) sets MYO_TEST_VALGRIND: there a test may leave out
 * solves that run no code path its other cases do not (valgrind is 40-60x slower). */
static inline int under_valgrind(void)
{
    return getenv("MYO_TEST_VALGRIND") != NULL;
}

#define CHECK_DONE()                                                                               \
    do {                                                                                           \
        if (check_failures > 0) {                                                                  \
            fprintf(stderr, "%d check(s) failed\n", check_failures);                               \
            return 1;                                                                              \
        }                                                                                          \
        printf("all checks passed\n");                                                             \
        return 0;                                                                                  \
    } while (0)

#endif
