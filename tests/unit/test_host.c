/* tests/unit/test_host.c — myo_host_tune_allocator() and myo_host_release_memory(): after the
 * tuning a freed large block is reused without the kernel's page faults (what MUMPS's
 * workspace gets at every factorization), and the release gives the memory back. Under
 * another allocator (ASan's, valgrind's) the tuning does nothing: skipped (exit 77). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include "check.h"
#include "myoshare/solve.h"

#define BLOCK ((size_t)64 << 20) /* above glibc's largest mmap threshold (32 MiB) */

static long minor_faults(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_minflt;
}

static long rss_pages(void)
{
    long size = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f == NULL)
        return -1;
    if (fscanf(f, "%ld %ld", &size, &resident) != 2)
        resident = -1;
    fclose(f);
    return resident;
}

/* Called through a volatile pointer, so that the compiler cannot see what it does: clang
 * removed a malloc, memset and free in a row (memory nobody reads), and the rounds then
 * counted no page fault at all. */
static void *(*volatile touch)(void *, int, size_t) = memset;

/* page faults of two rounds of allocate, touch, free, after one round to warm up */
static long faults_of_rounds(void)
{
    long before = 0;
    for (int round = 0; round < 3; round++) {
        if (round == 1)
            before = minor_faults();
        char *p = malloc(BLOCK);
        CHECK(p != NULL);
        if (p == NULL)
            return -1;
        touch(p, round + 1, BLOCK);
        free(p);
    }
    return minor_faults() - before;
}

/* ASan and valgrind replace malloc, and ignore mallopt() */
static int foreign_allocator(void)
{
#if defined(__SANITIZE_ADDRESS__)
    return 1;
#else
    char line[512];
    int found = 0;
    FILE *f = fopen("/proc/self/maps", "r");
    if (f == NULL)
        return 0;
    while (!found && fgets(line, sizeof line, f) != NULL)
        found = strstr(line, "vgpreload") != NULL;
    fclose(f);
    return found;
#endif
}

int main(void)
{
    if (foreign_allocator()) {
        printf("malloc is not glibc's here (ASan or valgrind): skipped\n");
        return 77;
    }
    long pages = (long)(BLOCK / (size_t)sysconf(_SC_PAGESIZE));
    long untuned = faults_of_rounds();
    myo_host_tune_allocator();
    long tuned = faults_of_rounds();
    printf("page faults of two 64 MiB rounds: %ld by default, %ld tuned (%ld pages each)\n",
           untuned, tuned, pages);
    CHECK(untuned > pages); /* glibc's default: every round from the kernel */
    CHECK(tuned < untuned / 20);
    /* the freed block is kept in the heap until released */
    long kept = rss_pages();
    myo_host_release_memory();
    long released = rss_pages();
    printf("resident pages: %ld kept, %ld after the release\n", kept, released);
    CHECK(kept > 0 && released > 0 && kept - released > pages / 2);
    CHECK_DONE();
}
