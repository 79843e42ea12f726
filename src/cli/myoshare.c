/* src/cli/myoshare.c — the command-line program: solve, validate, presets, export, sweep.
 *
 * DESIGN: a thin shell around the library. `solve` runs the very call the daemon's workers run
 * (myo_codec_decode_request, myo_solve, myo_codec_encode_result) and prints the result as one
 * JSON line on stdout (or, with --format csv|sto|schedule, that JSON rendered by
 * myo_codec_export_result, as the service renders a job's stored result); problems with the input
 * go to stderr as an RFC 9457 document. It owns one flag, set by SIGINT/SIGTERM, that the progress
 * hook turns into a cancelled solve (a second signal kills the process the default way). Exit
 * codes: 0 a solve happened (whatever its outcome) or the command succeeded, 2 invalid input or
 * usage, 1 anything else. Only main() decides the exit status.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "myoshare/codec.h"
#include "myoshare/problem.h"
#include "myoshare/result.h"
#include "myoshare/solve.h"
#include "sweep_cmd.h"

#ifndef MYO_VERSION
#define MYO_VERSION "0.1.0"
#endif

/* A request is a few kB; a cap keeps a mistaken `myoshare solve /dev/zero` from eating memory. */
#define REQUEST_MAX_BYTES ((size_t)64 << 20)

enum { EXIT_OK = 0, EXIT_FAIL = 1, EXIT_USAGE = 2 };

static volatile sig_atomic_t interrupted;

static const char usage_main[] =
    "usage: myoshare COMMAND [OPTIONS]\n"
    "\n"
    "Solves the muscle force-sharing problem with a muscle-fatigue model.\n"
    "\n"
    "commands:\n"
    "  solve FILE|- [--progress] [--format json|csv|sto|schedule]\n"
    "                             solve a JSON request, print the result (one JSON line, or\n"
    "                             a CSV or OpenSim .sto table, or the stimulation schedules)\n"
    "  export FILE|- --format csv|sto|schedule\n"
    "                             print a result (JSON, as solve prints it) as a table\n"
    "  validate FILE|-            check a request, print its canonical form\n"
    "  presets                    print the built-in muscle presets\n"
    "  sweep FILE|- [--jobs N] [--format json|csv] [--results DIR]\n"
    "                             solve every variant of a sweep (a base request and\n"
    "                             the values to vary) in parallel processes, print the\n"
    "                             summary: one row per variant\n"
    "\n"
    "options:\n"
    "  -h, --help     this help (also after a command)\n"
    "  --version      print the version\n"
    "\n"
    "exit status: 0 success (for solve: a result was produced, whatever its solver status),\n"
    "             2 invalid input (an RFC 9457 problem document on stderr) or a usage error\n"
    "               (what is wrong, then the usage, on stderr; nothing on stdout),\n"
    "             1 any other failure (a message on stderr)\n";

static const char usage_solve[] =
    "usage: myoshare solve FILE|- [--progress] [--format json|csv|sto|schedule]\n"
    "\n"
    "Reads a request (SPEC §3, api/schemas/request.schema.json) from FILE or stdin ('-'),\n"
    "solves it and prints the result as one JSON line on stdout. The exit status is 0 whenever\n"
    "a result was produced: read solver.status for how the solve ended. SIGINT cancels the\n"
    "solve (status \"cancelled\"); a second SIGINT kills it.\n"
    "\n"
    "  --progress        one JSON line per optimizer iteration on stderr\n"
    "  --format FORMAT   json (default): the result document (api/schemas/result.schema.json);\n"
    "                    csv: one row per sample, columns time_s, then M.excitation, M.active,\n"
    "                    M.resting, M.fatigued, M.activation, M.force_n for every muscle M,\n"
    "                    then moment_residual_nm (RFC 4180, CRLF line ends);\n"
    "                    sto: OpenSim storage, version 1 (time, then M.excitation,\n"
    "                    M.activation, M.active, M.resting, M.fatigued), tab-separated\n"
    "                    schedule: the stimulation schedules as CSV (time_s, then\n"
    "                    C.pulse_width_us or C.current_ma per channel C; one row per\n"
    "                    update at output.stimulation_rate_hz); needs a muscle with a\n"
    "                    stimulation channel (exit 2 otherwise, before solving)\n"
    "                    (the solver's status and indices are in the JSON only)\n"
    "  -h, --help        this help\n";

static const char usage_export[] =
    "usage: myoshare export FILE|- --format csv|sto|schedule\n"
    "\n"
    "Reads a result document (the JSON line of `myoshare solve`, or the result of a job) from\n"
    "FILE or stdin ('-') and prints it as `solve --format csv|sto|schedule` would. Exit 2\n"
    "when the input is not a result document, or has no schedules for --format schedule\n"
    "(an RFC 9457 problem document on stderr).\n";

static const char usage_validate[] =
    "usage: myoshare validate FILE|-\n"
    "\n"
    "Decodes and validates a request without solving it. Prints the canonical request (every\n"
    "field explicit, defaults filled in) on stdout and exits 0, or prints an RFC 9457 problem\n"
    "document on stderr and exits 2.\n";

static const char usage_presets[] = "usage: myoshare presets\n"
                                    "\n"
                                    "Prints the built-in muscle and limb presets as JSON.\n";

static bool is_help(const char *a)
{
    return strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0;
}

/* "myoshare: what 'arg'" (arg may be NULL) and the usage, on stderr. */
static int usage_error(const char *usage, const char *what, const char *arg)
{
    if (arg != NULL)
        fprintf(stderr, "myoshare: %s '%s'\n\n%s", what, arg, usage);
    else
        fprintf(stderr, "myoshare: %s\n\n%s", what, usage);
    return EXIT_USAGE;
}

/* Prints one line and checks that it reached the stream. */
static int put_line(FILE *f, const char *text)
{
    if (fputs(text, f) == EOF || fputc('\n', f) == EOF || fflush(f) == EOF)
        return -1;
    return 0;
}

static void print_problem(int http_status, const char *title, const char *detail,
                          const struct myo_error_list *errors)
{
    char *doc = myo_codec_encode_problem(http_status, title, detail, errors);
    if (doc != NULL) {
        put_line(stderr, doc);
        free(doc);
    } else {
        fprintf(stderr, "myoshare: %s: %s\n", title, detail != NULL ? detail : "");
    }
}

static void report_too_large(void)
{
    struct myo_error_list errors = {0};
    myo_error_list_add(&errors, MYO_E_LIMIT, "", "the request is larger than %zu MiB",
                       REQUEST_MAX_BYTES >> 20);
    print_problem(413, "Content Too Large", "the request exceeds the size limit", &errors);
}

/* Reads the whole of FILE (or stdin for "-") into a heap buffer. Returns 0, or 1 on an I/O
 * error, or 2 when the input exceeds the cap; either is reported on stderr. */
static int read_request(const char *path, char **out, size_t *out_len)
{
    bool use_stdin = strcmp(path, "-") == 0;
    FILE *f = use_stdin ? stdin : fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "myoshare: cannot open %s: %s\n", path, strerror(errno));
        return EXIT_FAIL;
    }
    size_t cap = (size_t)1 << 16, len = 0;
    char *buf = malloc(cap);
    int rc = EXIT_OK;
    if (buf == NULL)
        goto nomem;
    /* read at most one byte past the cap: enough to know the request is too large */
    while (len <= REQUEST_MAX_BYTES) {
        if (len == cap) {
            size_t ncap = cap * 2 > REQUEST_MAX_BYTES + 1 ? REQUEST_MAX_BYTES + 1 : cap * 2;
            char *b = realloc(buf, ncap);
            if (b == NULL)
                goto nomem;
            buf = b;
            cap = ncap;
        }
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0)
            break;
    }
    if (ferror(f)) {
        fprintf(stderr, "myoshare: cannot read %s: %s\n", path, strerror(errno));
        rc = EXIT_FAIL;
    } else if (len > REQUEST_MAX_BYTES) {
        report_too_large();
        rc = EXIT_USAGE;
    }
    goto done;
nomem:
    fprintf(stderr, "myoshare: out of memory reading %s\n", path);
    rc = EXIT_FAIL;
done:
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

/* Reads and decodes a request; on failure reports it and returns the exit status. */
static int load_request(const char *path, struct myo_problem *problem)
{
    char *text = NULL;
    size_t len = 0;
    int rc = read_request(path, &text, &len);
    if (rc != EXIT_OK)
        return rc;
    struct myo_error_list errors;
    enum myo_status st = myo_codec_decode_request(text, len, NULL, problem, &errors);
    free(text);
    if (st == MYO_OK)
        return EXIT_OK;
    if (st < 0) {
        fprintf(stderr, "myoshare: %s: %s\n", myo_status_str(st),
                errors.count > 0 ? errors.items[0].message : "");
        return EXIT_FAIL;
    }
    if (st == MYO_E_PARSE)
        print_problem(400, "Bad Request", "the request is not well-formed JSON", &errors);
    else
        print_problem(422, "Unprocessable Content", "the request failed validation", &errors);
    return EXIT_USAGE;
}

static int on_progress(const struct myo_progress *progress, void *user)
{
    bool print = *(const bool *)user;
    if (print) {
        /* a non-finite iterate cannot be encoded: skip that line rather than lie */
        char *line = myo_codec_encode_progress(progress, NULL);
        if (line != NULL) {
            put_line(stderr, line);
            free(line);
        }
    }
    return interrupted ? 1 : 0;
}

static void on_signal(int sig)
{
    (void)sig;
    interrupted = 1;
}

static void install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESETHAND; /* the second signal takes the default action */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

/* Renders a result document as the table format names and prints it on stdout. Returns 0, 2
 * when the text is not a result (a problem document on stderr), 1 otherwise. */
static int print_table(const char *json, size_t len, const char *format)
{
    enum myo_export_format f = MYO_EXPORT_CSV;
    myo_codec_export_format(format, &f);
    struct myo_error err;
    size_t n = 0;
    char *table = myo_codec_export_result(json, len, f, &n, &err);
    if (table == NULL) {
        if (err.code == MYO_E_PARSE) {
            struct myo_error_list errors = {0};
            myo_error_list_add(&errors, err.code, err.pointer, "%s", err.message);
            print_problem(422, "Unprocessable Content",
                          "the input cannot be rendered as that table (not a result document, "
                          "or, for the schedule, one without stimulation channels)",
                          &errors);
            return EXIT_USAGE;
        }
        fprintf(stderr, "myoshare: cannot render the result: %s\n", err.message);
        return EXIT_FAIL;
    }
    int rc = fwrite(table, 1, n, stdout) == n && fflush(stdout) == 0 ? EXIT_OK : EXIT_FAIL;
    if (rc != EXIT_OK)
        fprintf(stderr, "myoshare: cannot write the result: %s\n", strerror(errno));
    free(table);
    return rc;
}

static int cmd_solve(int argc, char **argv)
{
    const char *path = NULL, *format = "json";
    bool progress = false;
    for (int i = 0; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(usage_solve, stdout);
            return EXIT_OK;
        } else if (strcmp(argv[i], "--progress") == 0) {
            progress = true;
        } else if (strcmp(argv[i], "--format") == 0) {
            if (i + 1 == argc)
                return usage_error(usage_solve, "--format needs json, csv, sto or schedule", NULL);
            format = argv[++i];
            enum myo_export_format f;
            if (strcmp(format, "json") != 0 && !myo_codec_export_format(format, &f))
                return usage_error(usage_solve, "unknown format (json, csv, sto or schedule)",
                                   format);
        } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            return usage_error(usage_solve, "unknown option", argv[i]);
        } else if (path == NULL) {
            path = argv[i];
        } else {
            return usage_error(usage_solve, "unexpected argument", argv[i]);
        }
    }
    if (path == NULL)
        return usage_error(usage_solve, "solve needs a FILE (or - for stdin)", NULL);

    static struct myo_problem problem; /* ~10 kB: keep it off the stack */
    int rc = load_request(path, &problem);
    if (rc != EXIT_OK)
        return rc;
    if (strcmp(format, "schedule") == 0) {
        bool channel = false;
        for (int i = 0; i < problem.n_muscles; i++)
            channel = channel || problem.muscles[i].stimulation.enabled;
        if (!channel) {
            struct myo_error_list errors = {0};
            myo_error_list_add(&errors, MYO_E_INVALID, "/muscles",
                               "--format schedule needs a muscle with a stimulation channel "
                               "(muscles[].stimulation)");
            print_problem(422, "Unprocessable Content", "the request has no stimulation channel",
                          &errors);
            return EXIT_USAGE;
        }
    }

    install_signals();
    struct myo_solve_hooks hooks = {on_progress, &progress};
    struct myo_result result;
    struct myo_error err;
    myo_result_init(&result);
    myo_error_clear(&err);
    enum myo_status st = myo_solve(&problem, &hooks, &result, &err);
    if (st != MYO_OK) {
        myo_result_deinit(&result);
        if (st > 0) {
            /* decode validated already, so this is the solver's own stricter check */
            struct myo_error_list errors = {0};
            myo_error_list_add(&errors, st, err.pointer, "%s", err.message);
            print_problem(422, "Unprocessable Content", "the request failed validation", &errors);
            return EXIT_USAGE;
        }
        fprintf(stderr, "myoshare: solve failed: %s: %s\n", myo_status_str(st), err.message);
        return EXIT_FAIL;
    }
    char *json = myo_codec_encode_result(&result, &err);
    myo_result_deinit(&result);
    if (json == NULL) {
        fprintf(stderr, "myoshare: cannot encode the result: %s at %s: %s\n",
                myo_status_str(err.code), err.pointer[0] ? err.pointer : "/", err.message);
        return EXIT_FAIL;
    }
    if (strcmp(format, "json") == 0) {
        rc = put_line(stdout, json) == 0 ? EXIT_OK : EXIT_FAIL;
        if (rc != EXIT_OK)
            fprintf(stderr, "myoshare: cannot write the result: %s\n", strerror(errno));
        free(json);
        return rc;
    }
    rc = print_table(json, strlen(json), format);
    free(json);
    return rc == EXIT_USAGE ? EXIT_FAIL : rc; /* our own result is a result document */
}

static int cmd_export(int argc, char **argv)
{
    const char *path = NULL, *format = NULL;
    for (int i = 0; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(usage_export, stdout);
            return EXIT_OK;
        } else if (strcmp(argv[i], "--format") == 0) {
            if (i + 1 == argc)
                return usage_error(usage_export, "--format needs csv, sto or schedule", NULL);
            format = argv[++i];
            enum myo_export_format f;
            if (!myo_codec_export_format(format, &f))
                return usage_error(usage_export, "unknown format (csv, sto or schedule)", format);
        } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            return usage_error(usage_export, "unknown option", argv[i]);
        } else if (path == NULL) {
            path = argv[i];
        } else {
            return usage_error(usage_export, "unexpected argument", argv[i]);
        }
    }
    if (path == NULL)
        return usage_error(usage_export, "export needs a FILE (or - for stdin)", NULL);
    if (format == NULL)
        return usage_error(usage_export, "export needs --format csv, sto or schedule", NULL);
    char *text = NULL;
    size_t len = 0;
    int rc = read_request(path, &text, &len);
    if (rc != EXIT_OK)
        return rc;
    rc = print_table(text, len, format);
    free(text);
    return rc;
}

static int cmd_validate(int argc, char **argv)
{
    const char *path = NULL;
    for (int i = 0; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(usage_validate, stdout);
            return EXIT_OK;
        } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            return usage_error(usage_validate, "unknown option", argv[i]);
        } else if (path == NULL) {
            path = argv[i];
        } else {
            return usage_error(usage_validate, "unexpected argument", argv[i]);
        }
    }
    if (path == NULL)
        return usage_error(usage_validate, "validate needs a FILE (or - for stdin)", NULL);
    static struct myo_problem problem;
    int rc = load_request(path, &problem);
    if (rc != EXIT_OK)
        return rc;
    struct myo_error err;
    char *json = myo_codec_encode_request(&problem, &err);
    if (json == NULL) {
        fprintf(stderr, "myoshare: cannot encode the request: %s\n", err.message);
        return EXIT_FAIL;
    }
    rc = put_line(stdout, json) == 0 ? EXIT_OK : EXIT_FAIL;
    free(json);
    return rc;
}

static int cmd_presets(int argc, char **argv)
{
    for (int i = 0; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(usage_presets, stdout);
            return EXIT_OK;
        }
        return usage_error(usage_presets, "unexpected argument", argv[i]);
    }
    struct myo_error err;
    char *json = myo_codec_encode_presets(&err);
    if (json == NULL) {
        fprintf(stderr, "myoshare: cannot encode the presets: %s\n", err.message);
        return EXIT_FAIL;
    }
    int rc = put_line(stdout, json) == 0 ? EXIT_OK : EXIT_FAIL;
    free(json);
    return rc;
}

int main(int argc, char **argv)
{
    /* MUMPS orders the KKT matrix with SCOTCH, whose threads make the ordering, and so the
     * iterates, differ from run to run (measured: 376-424 iterations for the same request).
     * One SCOTCH thread makes every solve reproducible; a value set by the user wins. */
    setenv("SCOTCH_PTHREAD_NUMBER", "1", 0);
    myo_host_tune_allocator(); /* MUMPS's workspace stays in the heap (myoshare/solve.h) */
    if (argc < 2)
        return usage_error(usage_main, "no command given", NULL);
    const char *cmd = argv[1];
    int rc;
    if (is_help(cmd)) {
        fputs(usage_main, stdout);
        rc = EXIT_OK;
    } else if (strcmp(cmd, "--version") == 0) {
        printf("myoshare %s\n", MYO_VERSION);
        rc = EXIT_OK;
    } else if (strcmp(cmd, "solve") == 0) {
        rc = cmd_solve(argc - 2, argv + 2);
    } else if (strcmp(cmd, "validate") == 0) {
        rc = cmd_validate(argc - 2, argv + 2);
    } else if (strcmp(cmd, "presets") == 0) {
        rc = cmd_presets(argc - 2, argv + 2);
    } else if (strcmp(cmd, "export") == 0) {
        rc = cmd_export(argc - 2, argv + 2);
    } else if (strcmp(cmd, "sweep") == 0) {
        rc = myo_cli_sweep(argc - 2, argv + 2);
    } else if (cmd[0] == '-') {
        rc = usage_error(usage_main, "unknown option", cmd);
    } else {
        rc = usage_error(usage_main, "unknown command", cmd);
    }
    return rc;
}
