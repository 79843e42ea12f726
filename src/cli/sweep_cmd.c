/* src/cli/sweep_cmd.c — `myoshare sweep`: every variant of a sweep document, solved in worker
 * processes, and the summary.
 *
 * DESIGN: the parent expands and validates the whole sweep first (myo_sweep_expand: one bad
 * variant and nothing runs, exit 2), then forks one worker process per variant, at most --jobs
 * at once: processes, never threads, for Ipopt 3.11.9's sequential MUMPS is not thread-safe
 * (myoshare/solve.h). Nothing has been solved in the parent when it forks, so each worker
 * starts from the state a fresh `myoshare solve` starts from and runs the very calls it runs
 * (myo_codec_decode_request, myo_solve, myo_codec_encode_result): a row is what solving that
 * variant alone gives. A worker writes its summary row (myo_sweep_encode_row) as one line to
 * its own pipe, and with --results its full result to DIR/<index>.json (a temporary name,
 * then rename), then _exit()s. The parent poll()s the pipes, reaps a worker when its pipe
 * closes and keeps the row in the variant's slot, so the summary is in request order whatever
 * the order of completion. A worker that dies or exits before its row is complete gets a row
 * with status "error" and what happened: no row is lost (a complete row counts, whatever the
 * worker's exit status). SIGINT or SIGTERM: no new worker starts, the running ones are asked
 * to cancel (their rows say "cancelled"), the variants not started get status "cancelled", and
 * the summary is printed; a second signal kills the parent the default way. The only state is
 * this file's signal flag.
 *
 * --warm-start (off by default) changes one thing: a chain of neighbours (variants that differ
 * from the one before only in the next value of the grid's last numeric axis,
 * myo_sweep_variant.neighbour) is one worker's task, solved in order, each variant from the
 * result of the one before (myo_solve_from); the worker writes one row per variant, in order.
 * Chains are split in halves while there are fewer of them than workers. Those rows are not
 * what the variant alone gives (another local optimum for fatigue, the only objective it
 * applies to): docs/performance.md, "Warm starts between neighbours".
 */
#include "sweep_cmd.h"

#include <errno.h>
#include <limits.h>
#include <poll.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "myoshare/codec.h"
#include "myoshare/problem.h"
#include "myoshare/result.h"
#include "myoshare/solve.h"
#include "myoshare/sweep.h"

/* A sweep document holds at most MYO_SWEEP_VALUES_MAX values: a few MB at most. */
#define SWEEP_MAX_BYTES ((size_t)16 << 20)
#define JOBS_MAX 256

enum { EXIT_OK = 0, EXIT_FAIL = 1, EXIT_USAGE = 2 };
/* a worker's exit status when its row went out but its --results file could not be written */
#define WORKER_RESULTS_FAILED 3

static volatile sig_atomic_t interrupted;

const char myo_cli_sweep_usage[] =
    "usage: myoshare sweep FILE|- [--jobs N] [--format json|csv] [--results DIR]\n"
    "                      [--max-variants N] [--progress] [--warm-start]\n"
    "\n"
    "Reads a sweep (api/schemas/sweep.schema.json): {\"base\": REQUEST, \"grid\": {POINTER:\n"
    "[VALUES]}, \"variants\": [{POINTER: VALUE}]}, POINTER an RFC 6901 pointer into the base\n"
    "(\"/load/weight_n\", \"/objective/kind\"). Every variant is validated first: one bad\n"
    "variant and nothing is solved (exit 2, a problem document on stderr whose pointers name\n"
    "the variant's value, e.g. /variants/2/~1load~1weight_n or /grid/~1horizon_s/1). Then the\n"
    "variants are solved in worker processes and the summary is printed on stdout, one row per\n"
    "variant in the order of the sweep (variants outer, grid axes in document order, the last\n"
    "fastest): index, variant, status, iterations, indices, objective_value, endurance_s,\n"
    "static_endurance_s, max_moment_residual_nm, max_relative_moment_error, passed, wall_time_s.\n"
    "\n"
    "  --jobs N           at most N variants at once (default: the online processors)\n"
    "  --format json|csv  one JSON line {\"variants\", \"rows\"} (default) or CSV with a header\n"
    "  --results DIR      also write each variant's full result to DIR/<index>.json\n"
    "  --max-variants N   refuse sweeps of more than N variants (default 100, at most 1000)\n"
    "  --progress         each row on stderr as its variant finishes\n"
    "  --warm-start       start each fatigue variant that differs from the one before only\n"
    "                     in the next value of the grid's last (numeric) axis from that\n"
    "                     one's solution, the chain solved in order in one worker. Off by\n"
    "                     default: those rows are then another local optimum than the\n"
    "                     variant solved alone (docs/performance.md, \"Warm starts between\n"
    "                     neighbours\"); other rows are unchanged\n"
    "  -h, --help         this help\n"
    "\n"
    "Exit 0 when the summary was printed (read each row's status), 2 invalid input or usage,\n"
    "1 other failures. SIGINT cancels the running variants and skips the rest (status\n"
    "\"cancelled\"); a second SIGINT kills myoshare.\n";

static void on_signal(int sig)
{
    (void)sig;
    interrupted = 1;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int usage_error(const char *what, const char *arg)
{
    if (arg != NULL)
        fprintf(stderr, "myoshare: %s '%s'\n\n%s", what, arg, myo_cli_sweep_usage);
    else
        fprintf(stderr, "myoshare: %s\n\n%s", what, myo_cli_sweep_usage);
    return EXIT_USAGE;
}

static void print_problem(int http_status, const char *title, const char *detail,
                          const struct myo_error_list *errors)
{
    char *doc = myo_codec_encode_problem(http_status, title, detail, errors);
    if (doc != NULL) {
        fprintf(stderr, "%s\n", doc);
        free(doc);
    } else {
        fprintf(stderr, "myoshare: %s: %s\n", title, detail != NULL ? detail : "");
    }
}

/* The whole of FILE (or stdin for "-"). Returns an exit status; reports on stderr. */
static int read_all(const char *path, char **out, size_t *out_len)
{
    bool use_stdin = strcmp(path, "-") == 0;
    FILE *f = use_stdin ? stdin : fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "myoshare: cannot open %s: %s\n", path, strerror(errno));
        return EXIT_FAIL;
    }
    size_t cap = 0, len = 0;
    char *buf = NULL;
    int rc = EXIT_OK;
    for (;;) {
        if (len == cap) {
            if (cap > SWEEP_MAX_BYTES)
                break;
            size_t ncap = cap == 0 ? (size_t)1 << 16 : cap * 2;
            char *b = realloc(buf, ncap);
            if (b == NULL) {
                fprintf(stderr, "myoshare: out of memory reading %s\n", path);
                rc = EXIT_FAIL;
                break;
            }
            buf = b;
            cap = ncap;
        }
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0)
            break;
    }
    if (rc == EXIT_OK && ferror(f)) {
        fprintf(stderr, "myoshare: cannot read %s: %s\n", path, strerror(errno));
        rc = EXIT_FAIL;
    } else if (rc == EXIT_OK && len > SWEEP_MAX_BYTES) {
        struct myo_error_list errors = {0};
        myo_error_list_add(&errors, MYO_E_LIMIT, "", "the sweep is larger than %zu MiB",
                           SWEEP_MAX_BYTES >> 20);
        print_problem(413, "Content Too Large", "the sweep exceeds the size limit", &errors);
        rc = EXIT_USAGE;
    }
    if (!use_stdin)
        fclose(f);
    if (rc != EXIT_OK) {
        free(buf);
        return rc;
    }
    *out = buf;
    *out_len = len;
    return EXIT_OK;
}

static bool parse_count(const char *s, int lo, int hi, int *out)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi)
        return false;
    *out = (int)v;
    return true;
}

static bool write_all(int fd, const char *s, size_t n)
{
    while (n > 0) {
        ssize_t w = write(fd, s, n);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return false;
        s += w;
        n -= (size_t)w;
    }
    return true;
}

/* ================================ the worker ================================ */

static int worker_progress(const struct myo_progress *progress, void *user)
{
    (void)progress;
    (void)user;
    return interrupted ? 1 : 0;
}

/* DIR/<index>.json, written under a temporary name and renamed: never half a file. */
static bool write_result_file(const char *dir, int index, const char *json)
{
    char path[PATH_MAX], tmp[PATH_MAX];
    if (snprintf(path, sizeof path, "%s/%d.json", dir, index) >= (int)sizeof path ||
        snprintf(tmp, sizeof tmp, "%s/.%d.json.%ld", dir, index, (long)getpid()) >= (int)sizeof tmp)
        return false;
    FILE *f = fopen(tmp, "wb");
    if (f == NULL)
        return false;
    bool ok = fputs(json, f) != EOF && fputc('\n', f) != EOF;
    ok = fclose(f) == 0 && ok;
    if (ok && rename(tmp, path) != 0)
        ok = false;
    if (!ok) {
        fprintf(stderr, "myoshare: cannot write %s: %s\n", path, strerror(errno));
        unlink(tmp);
    }
    return ok;
}

/* Solves variant index, from *warm when it is not NULL (myo_solve_from), writes its row to fd
 * and leaves its result in *result (the caller's to deinit). Returns the exit status so far. */
static int solve_one(const struct myo_sweep_variant *v, int index, int fd, const char *results_dir,
                     const struct myo_result *warm, struct myo_result *result)
{
    static struct myo_problem problem; /* ~10 kB: off the stack */
    struct myo_error_list errors;
    struct myo_error err;
    char why[MYO_ERROR_MESSAGE_MAX + MYO_ERROR_POINTER_MAX + 64];
    char *row = NULL, *json = NULL;
    int rc = 0;
    double t0 = now_s();
    myo_result_init(result);
    myo_error_clear(&err);
    enum myo_status st =
        myo_codec_decode_request(v->request, v->request_len, NULL, &problem, &errors);
    if (st != MYO_OK) {
        /* validated by the parent with the same call: only memory can be missing */
        snprintf(why, sizeof why, "the request does not decode: %s",
                 errors.count > 0 ? errors.items[0].message : myo_status_str(st));
        goto failed;
    }
    struct myo_solve_hooks hooks = {worker_progress, NULL};
    st = myo_solve_from(&problem, warm, &hooks, result, &err);
    if (st != MYO_OK) {
        snprintf(why, sizeof why, "the solve failed: %s: %s%s%s", myo_status_str(st), err.message,
                 err.pointer[0] != '\0' ? " at " : "", err.pointer);
        goto failed;
    }
    json = myo_codec_encode_result(result, &err);
    if (json == NULL) {
        snprintf(why, sizeof why, "the result cannot be encoded: %s at %s: %s",
                 myo_status_str(err.code), err.pointer[0] ? err.pointer : "/", err.message);
        goto failed;
    }
    row = myo_sweep_encode_row(index, v->variant, json, strlen(json), &err);
    if (row == NULL) {
        snprintf(why, sizeof why, "the row cannot be encoded: %s", err.message);
        goto failed;
    }
    if (results_dir != NULL && !write_result_file(results_dir, index, json))
        rc = WORKER_RESULTS_FAILED;
    goto send;
failed:
    row = myo_sweep_encode_failed_row(index, v->variant, "error", why, now_s() - t0);
send:
    if (row == NULL || !write_all(fd, row, strlen(row)) || !write_all(fd, "\n", 1))
        rc = 1;
    free(row);
    free(json);
    return rc;
}

/* Solves variants first .. first + count - 1 in order, each row a line on fd; with warm, each
 * after the first from the result of the one before (a chain of neighbours along the grid's
 * last axis). The worker's whole life; returns its exit status. */
static int worker(const struct myo_sweep *sweep, int first, int count, bool warm, int fd,
                  const char *results_dir)
{
    struct myo_result prev, cur;
    myo_result_init(&prev);
    int rc = 0;
    for (int k = first; k < first + count && rc != 1; k++) {
        int r = solve_one(&sweep->variants[k], k, fd, results_dir, warm && k > first ? &prev : NULL,
                          &cur);
        if (r != 0 && rc == 0)
            rc = r;
        myo_result_deinit(&prev);
        prev = cur;
    }
    myo_result_deinit(&prev);
    return rc;
}

/* ================================ the parent ================================ */

/* A slot is one worker's task: variants first .. first + count - 1 (count > 1 only for a
 * chain of warm-started neighbours), each row one line of its pipe. */
struct slot {
    int first, count;
    pid_t pid; /* > 0 while running */
    int fd;    /* read end of its pipe while running */
    double t0; /* when it started */
    char *buf; /* what the worker wrote */
    size_t len, cap;
    bool lost; /* out of memory for what it wrote: its rows become error rows */
};

static void slot_read(struct slot *s)
{
    char scratch[4096];
    if (s->cap - s->len < 4096 && !s->lost) {
        size_t ncap = s->cap == 0 ? 8192 : s->cap * 2;
        char *b = realloc(s->buf, ncap);
        if (b != NULL) {
            s->buf = b;
            s->cap = ncap;
        } else {
            s->lost = true; /* read on and drop: the row becomes an error row */
        }
    }
    if (s->lost) {
        ssize_t n = read(s->fd, scratch, sizeof scratch);
        if (n > 0 || (n < 0 && (errno == EINTR || errno == EAGAIN)))
            return;
        close(s->fd);
        s->fd = -1;
        return;
    }
    ssize_t n = read(s->fd, s->buf + s->len, s->cap - s->len - 1);
    if (n < 0 && (errno == EINTR || errno == EAGAIN))
        return;
    if (n > 0) {
        s->len += (size_t)n;
        s->buf[s->len] = '\0';
        return;
    }
    close(s->fd); /* end of file or a read error: the worker is done with its pipe */
    s->fd = -1;
}

/* The rows of a worker whose pipe has closed: its own lines, in order, and for the variants it
 * wrote no complete line for, what happened to it. */
static void slot_reap(struct slot *s, const struct myo_sweep *sweep, char **rows,
                      bool *results_failed)
{
    int status = 0;
    while (waitpid(s->pid, &status, 0) < 0 && errno == EINTR)
        ;
    s->pid = 0;
    bool exited = WIFEXITED(status);
    int code = exited ? WEXITSTATUS(status) : -1;
    if (code == WORKER_RESULTS_FAILED)
        *results_failed = true;
    /* a complete row is the variant's result, whatever happened after it was written (the
     * results file, a leak checker's exit status) */
    int k = 0;
    char *line = s->lost ? NULL : s->buf;
    while (k < s->count && line != NULL && line < s->buf + s->len) {
        char *nl = memchr(line, '\n', (size_t)(s->buf + s->len - line));
        if (nl == NULL || line[0] != '{')
            break;
        *nl = '\0';
        rows[s->first + k] = strdup(line);
        k++;
        line = nl + 1;
    }
    char why[160];
    if (s->lost)
        snprintf(why, sizeof why, "out of memory reading the worker's row");
    else if (WIFSIGNALED(status))
        snprintf(why, sizeof why, "the worker process died of signal %d (%s) without a result",
                 WTERMSIG(status), strsignal(WTERMSIG(status)));
    else
        snprintf(why, sizeof why, "the worker process exited with status %d without a result",
                 code);
    for (; k < s->count; k++)
        rows[s->first + k] = myo_sweep_encode_failed_row(
            s->first + k, sweep->variants[s->first + k].variant, "error", why, now_s() - s->t0);
    free(s->buf);
    s->buf = NULL;
}

/* Starts variant index in a worker; false (with a row saying why) when it cannot. */
/* What the parent allocates for a run; a worker frees what it does not use (so that a leak
 * checker following the fork sees nothing lost). */
struct run {
    struct slot *slots; /* one per task */
    struct pollfd *pfd; /* one per worker */
    int *which;         /* the task of each pfd */
};

/* The rows of a task that cannot start. */
static void slot_fail(const struct slot *s, const struct myo_sweep *sweep, char **rows,
                      const char *why)
{
    for (int k = s->first; k < s->first + s->count; k++)
        rows[k] = myo_sweep_encode_failed_row(k, sweep->variants[k].variant, "error", why, 0);
}

static bool slot_start(struct run *run, int n, int task, const struct myo_sweep *sweep, bool warm,
                       const char *results_dir, char **rows)
{
    struct slot *slots = run->slots;
    struct slot *s = &slots[task];
    int p[2];
    s->t0 = now_s();
    if (pipe(p) != 0) {
        slot_fail(s, sweep, rows, "cannot create a pipe for the worker");
        return false;
    }
    fflush(NULL); /* nothing buffered is written twice */
    pid_t pid = fork();
    if (pid < 0) {
        char why[160];
        snprintf(why, sizeof why, "cannot start a worker process: %s", strerror(errno));
        close(p[0]);
        close(p[1]);
        slot_fail(s, sweep, rows, why);
        return false;
    }
    if (pid == 0) {
        /* a cancel, not a death, for the parent's forwarded SIGINT and the terminal's both */
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, NULL);
        sigaction(SIGTERM, &sa, NULL);
        close(p[0]);
        for (int i = 0; i < n; i++)
            if (slots[i].pid > 0 && slots[i].fd >= 0)
                close(slots[i].fd);
        free(run->pfd);
        free(run->which);
        run->pfd = NULL;
        run->which = NULL;
        _exit(worker(sweep, s->first, s->count, warm, p[1], results_dir));
    }
    close(p[1]);
    s->pid = pid;
    s->fd = p[0];
    return true;
}

/* Runs every variant, at most jobs workers at once; fills rows[i]. With warm, a chain of
 * neighbours (myo_sweep_variant.neighbour) is one task, solved in order in one worker, each
 * from the one before; otherwise every variant is a task of its own. */
static void run_all(const struct myo_sweep *sweep, int jobs, bool warm, const char *results_dir,
                    bool progress, char **rows, bool *results_failed)
{
    int n = sweep->n_variants, ntasks = 0;
    struct slot *slots = calloc((size_t)n, sizeof *slots);
    struct run run = {slots, calloc((size_t)jobs, sizeof *run.pfd),
                      calloc((size_t)jobs, sizeof *run.which)};
    struct pollfd *pfd = run.pfd;
    int *which = run.which;
    if (slots == NULL || pfd == NULL || which == NULL) {
        for (int i = 0; i < n; i++)
            rows[i] = myo_sweep_encode_failed_row(i, sweep->variants[i].variant, "error",
                                                  "out of memory", 0);
        goto done;
    }
    for (int i = 0; i < n; i++) {
        if (warm && ntasks > 0 && sweep->variants[i].neighbour == i - 1) {
            slots[ntasks - 1].count++;
            continue;
        }
        slots[ntasks].first = i;
        slots[ntasks].count = 1;
        slots[ntasks].fd = -1;
        ntasks++;
    }
    /* fewer chains than workers: the longest split in halves (its second half starts cold),
     * or a one-axis grid would run in one worker */
    while (ntasks < jobs) {
        int longest = 0;
        for (int t = 1; t < ntasks; t++)
            if (slots[t].count > slots[longest].count)
                longest = t;
        if (slots[longest].count < 2)
            break;
        memmove(&slots[longest + 2], &slots[longest + 1],
                sizeof *slots * (size_t)(ntasks - longest - 1));
        struct slot *a = &slots[longest], *b = &slots[longest + 1];
        int half = (a->count + 1) / 2;
        b->first = a->first + half;
        b->count = a->count - half;
        b->fd = -1;
        a->count = half;
        ntasks++;
    }
    int next = 0, running = 0;
    bool forwarded = false;
    for (;;) {
        while (!interrupted && running < jobs && next < ntasks) {
            if (slot_start(&run, ntasks, next, sweep, warm, results_dir, rows))
                running++;
            next++;
        }
        if (interrupted && !forwarded) {
            /* the workers cancel their solves (their handler does not reset) */
            for (int i = 0; i < ntasks; i++)
                if (slots[i].pid > 0)
                    kill(slots[i].pid, SIGINT);
            forwarded = true;
        }
        if (running == 0)
            break;
        int np = 0;
        for (int i = 0; i < ntasks && np < jobs; i++)
            if (slots[i].pid > 0) {
                pfd[np].fd = slots[i].fd;
                pfd[np].events = POLLIN;
                pfd[np].revents = 0;
                which[np++] = i;
            }
        if (poll(pfd, (nfds_t)np, -1) < 0)
            continue; /* EINTR: look at the flag again */
        for (int k = 0; k < np; k++) {
            if (pfd[k].revents == 0)
                continue;
            struct slot *s = &slots[which[k]];
            slot_read(s);
            if (s->fd >= 0)
                continue;
            slot_reap(s, sweep, rows, results_failed);
            running--;
            for (int i = s->first; progress && i < s->first + s->count; i++)
                if (rows[i] != NULL)
                    fprintf(stderr, "%s\n", rows[i]);
        }
    }
    for (int t = next; t < ntasks; t++)
        for (int i = slots[t].first; i < slots[t].first + slots[t].count; i++)
            rows[i] = myo_sweep_encode_failed_row(i, sweep->variants[i].variant, "cancelled",
                                                  "not started: interrupted", 0);
    for (int t = 0; t < ntasks; t++)
        free(slots[t].buf);
done:
    free(slots);
    free(pfd);
    free(which);
}

int myo_cli_sweep(int argc, char **argv)
{
    const char *path = NULL, *format = "json", *results_dir = NULL;
    bool progress = false, warm = false;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int jobs = cores < 1 ? 1 : cores > JOBS_MAX ? JOBS_MAX : (int)cores;
    struct myo_sweep_settings settings;
    myo_sweep_settings_default(&settings);
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        bool has_value = i + 1 < argc;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(myo_cli_sweep_usage, stdout);
            return EXIT_OK;
        } else if (strcmp(a, "--jobs") == 0) {
            if (!has_value || !parse_count(argv[++i], 1, JOBS_MAX, &jobs))
                return usage_error("--jobs needs a number of workers from 1 to 256, got",
                                   has_value ? argv[i] : "");
        } else if (strcmp(a, "--max-variants") == 0) {
            if (!has_value ||
                !parse_count(argv[++i], 1, MYO_SWEEP_VARIANTS_CEILING, &settings.max_variants))
                return usage_error("--max-variants needs a number from 1 to 1000, got",
                                   has_value ? argv[i] : "");
        } else if (strcmp(a, "--format") == 0) {
            if (!has_value || (strcmp(argv[i + 1], "json") != 0 && strcmp(argv[i + 1], "csv") != 0))
                return usage_error("--format needs json or csv, got", has_value ? argv[i + 1] : "");
            format = argv[++i];
        } else if (strcmp(a, "--results") == 0) {
            if (!has_value)
                return usage_error("--results needs a directory", NULL);
            results_dir = argv[++i];
        } else if (strcmp(a, "--progress") == 0) {
            progress = true;
        } else if (strcmp(a, "--warm-start") == 0) {
            warm = true;
        } else if (a[0] == '-' && a[1] != '\0') {
            return usage_error("unknown option", a);
        } else if (path == NULL) {
            path = a;
        } else {
            return usage_error("unexpected argument", a);
        }
    }
    if (path == NULL)
        return usage_error("sweep needs a FILE (or - for stdin)", NULL);

    char *text = NULL;
    size_t len = 0;
    int rc = read_all(path, &text, &len);
    if (rc != EXIT_OK)
        return rc;
    struct myo_sweep sweep;
    struct myo_error_list errors;
    enum myo_status st = myo_sweep_expand(text, len, &settings, &sweep, &errors);
    free(text);
    if (st != MYO_OK) {
        if (st < 0) {
            fprintf(stderr, "myoshare: %s: %s\n", myo_status_str(st),
                    errors.count > 0 ? errors.items[0].message : "");
            return EXIT_FAIL;
        }
        if (st == MYO_E_PARSE)
            print_problem(400, "Bad Request", "the sweep is not well-formed JSON", &errors);
        else
            print_problem(422, "Unprocessable Content",
                          "the sweep failed validation (no variant was solved)", &errors);
        return EXIT_USAGE;
    }
    if (results_dir != NULL && mkdir(results_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "myoshare: cannot create %s: %s\n", results_dir, strerror(errno));
        myo_sweep_deinit(&sweep);
        return EXIT_FAIL;
    }
    if (jobs > sweep.n_variants)
        jobs = sweep.n_variants;

    /* the parent's second signal takes the default action (SA_RESETHAND); the workers set a
     * handler of their own that stays */
    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESETHAND;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);

    bool results_failed = false;
    char **rows = calloc((size_t)sweep.n_variants, sizeof *rows);
    if (rows == NULL) {
        fprintf(stderr, "myoshare: out of memory\n");
        myo_sweep_deinit(&sweep);
        return EXIT_FAIL;
    }
    run_all(&sweep, jobs, warm, results_dir, progress, rows, &results_failed);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);

    rc = EXIT_OK;
    char *summary = NULL;
    for (int i = 0; i < sweep.n_variants; i++)
        if (rows[i] == NULL)
            rc = EXIT_FAIL; /* out of memory for a row */
    if (rc == EXIT_OK)
        summary = myo_sweep_encode_summary(sweep.n_variants, rows);
    char *out = summary;
    struct myo_error err;
    myo_error_clear(&err);
    if (summary != NULL && strcmp(format, "csv") == 0)
        out = myo_sweep_summary_csv(summary, strlen(summary), &err);
    if (out == NULL) {
        fprintf(stderr, "myoshare: cannot encode the summary: %s\n",
                err.message[0] != '\0' ? err.message : "out of memory");
        rc = EXIT_FAIL;
    } else {
        size_t n = strlen(out);
        bool csv = out != summary;
        if (fwrite(out, 1, n, stdout) != n || (!csv && fputc('\n', stdout) == EOF) ||
            fflush(stdout) == EOF) {
            fprintf(stderr, "myoshare: cannot write the summary: %s\n", strerror(errno));
            rc = EXIT_FAIL;
        }
    }
    if (results_failed) {
        fprintf(stderr, "myoshare: some results could not be written to %s\n", results_dir);
        rc = EXIT_FAIL;
    }
    if (out != summary)
        free(out);
    free(summary);
    for (int i = 0; i < sweep.n_variants; i++)
        free(rows[i]);
    free(rows);
    myo_sweep_deinit(&sweep);
    return rc;
}
