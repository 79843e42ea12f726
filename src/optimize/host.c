/* src/optimize/host.c — process settings for programs that run solves (myoshare/solve.h).
 *
 * DESIGN: MUMPS allocates its factor workspace at every factorization and frees the previous
 * one. glibc serves blocks above its mmap threshold (128 KiB to 32 MiB, adaptive) straight from
 * the kernel, so every factorization of a large system page-faults and zeroes its whole
 * workspace afresh. Measured, 30 muscles, 600 s, 6000
 * intervals, activation (docs/performance.md): 11 factorizations 25.8 s -> 13.0 s, the solve
 * 47.6 s -> 36.7 s, 1.57 M -> 0.33 M page faults, peak RSS 1.29 -> 1.33 GB. The library never
 * calls these itself: they change the whole process.
 */
#include "myoshare/solve.h"

#include <stdlib.h> /* defines __GLIBC__ under glibc */
#ifdef __GLIBC__
#include <malloc.h>
#endif

void myo_host_tune_allocator(void)
{
#ifdef __GLIBC__
    /* no mmap for large blocks: they come from the heap and go back to it */
    mallopt(M_MMAP_MAX, 0);
    /* and the heap is not trimmed after each free (myo_host_release_memory() trims it) */
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_TOP_PAD, 64 << 20);
#endif
}

void myo_host_release_memory(void)
{
#ifdef __GLIBC__
    malloc_trim(0);
#endif
}
