/* src/service/main.c — myoshared, the HTTP daemon: flags, start-up, signals, drain.
 *
 * DESIGN: main() parses the flags, blocks SIGTERM/SIGINT/SIGHUP before any thread exists (so
 * every thread inherits the mask and the signals stay pending for main alone), ignores
 * SIGPIPE, and starts the parts: the job store (--data-dir, or --store for PostgreSQL; a
 * store it cannot open or write is a clear error and exit 1, never a half-working daemon),
 * the job table with the jobs the store recovered, the worker pool (which re-executes this
 * binary with the hidden --worker flag for each worker process) and the HTTP server. Then it
 * waits in sigtimedwait(), waking every MAINTAIN_INTERVAL_S for retention and for retrying
 * unsaved results. SIGTERM or SIGINT drains: /readyz turns 503, submissions are refused with
 * 503, queued jobs stay queued in the store, running jobs get --grace-s to finish (then their
 * workers are killed and the jobs are left queued in the store for the next start), open
 * streams of finished jobs get their final event and end, and the process exits 0. SIGHUP
 * reloads the --auth-tokens file (a bad file keeps the old set).
 * Only main() decides the exit status.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "http/http.h"
#include "jobs/jobs.h"
#include "jobs/pool.h"
#include "jobs/sweeps.h"
#include "jobs/worker.h"
#include "log/log.h"
#include "myoshare/codec.h"
#include "myoshare/sweep.h"
#include "store/store.h"

#ifndef MYO_VERSION
#define MYO_VERSION "0.1.0"
#endif

#ifndef MYO_ASSET_DIR
#define MYO_ASSET_DIR "/usr/share/javascript/dygraphs"
#endif

#define STREAM_FLUSH_WAIT_S 5.0
#define MAINTAIN_INTERVAL_S 10.0

enum { EXIT_OK = 0, EXIT_FAIL = 1, EXIT_USAGE = 2 };

#define CORS_ORIGINS_MAX 32

struct options {
    const char *listen;
    const char *port_file;
    long workers;
    long queue_size;
    long max_body_bytes;
    double job_time_limit_s;
    double kill_grace_s;
    long connection_timeout_s;
    long max_connections;
    long max_per_ip;
    double heartbeat_s;
    double grace_s;
    long max_jobs;
    long max_jobs_bytes;
    long max_events;
    long worker_nice;
    enum myo_log_level log_level;
    const char *log_level_name;
    /* access control and limits (issue #4) */
    const char *auth_tokens;
    const char *metrics_token;
    bool insecure_no_auth;
    const char *tls_cert, *tls_key;
    long max_header_bytes;
    double rate_limit, rate_burst;
    long max_streams;
    struct myo_limits limits;
    /* durability */
    const char *data_dir;
    const char *store_url; /* NULL: SQLite under data_dir */
    long max_attempts;
    double retain_days;
    long retain_jobs;
    /* the planning page and CORS (issue #20) */
    const char *cors_origins[CORS_ORIGINS_MAX + 1]; /* NULL-terminated */
    int n_cors;
    const char *asset_dir; /* NULL: the built-in default */
    double lease_s;
    long max_variants; /* POST /v1/sweeps (issue #19) */
};

static const char usage[] =
    "usage: myoshared [OPTIONS]\n"
    "\n"
    "Serves the myoshare solver over HTTP: JSON jobs are queued, solved by a pool of worker\n"
    "processes and their progress and results streamed back (API: api/openapi.yaml;\n"
    "operations: docs/operations.md). Logs are JSON lines on stderr.\n"
    "\n"
    "  --listen HOST:PORT          address to listen on (default 127.0.0.1:8080);\n"
    "                              port 0 picks a free port, [ADDR]:PORT for IPv6\n"
    "  --port-file PATH            write the bound port to PATH once listening\n"
    "  --workers N                 worker processes, one solve each (default: online CPUs)\n"
    "  --queue-size N              jobs waiting for a worker, at most (default 64); a submit\n"
    "                              beyond is answered 503 with Retry-After\n"
    "  --max-body-bytes N          largest request body (default 1048576); beyond, 413\n"
    "  --job-time-limit-s S        cap on a job's solver.time_limit_s (default 600)\n"
    "  --kill-grace-s S            SIGKILL a worker S past its job's time limit, or S after a\n"
    "                              cancel it ignored (default 5)\n"
    "  --connection-timeout-s N    close a connection idle or stalled for N s (default 30)\n"
    "  --max-connections N         open connections at most (default 512)\n"
    "  --max-connections-per-ip N  open connections from one address (default 256; 0: none)\n"
    "  --heartbeat-s S             heartbeat on an idle event stream every S (default 15;\n"
    "                              at most half the connection timeout)\n"
    "  --grace-s S                 on SIGTERM, time running jobs get to finish (default 30)\n"
    "  --max-jobs N                finished jobs cached in memory (default 1000); older ones\n"
    "                              are read back from the store\n"
    "  --max-jobs-bytes N          ... and their results and events at most N bytes in all\n"
    "                              (default 268435456)\n"
    "  --max-events N              iteration events kept per job; beyond, thinned (default "
    "1000)\n"
    "  --worker-nice N             nice value of the worker processes, 0-19 (default 0)\n"
    "  --log-level LEVEL           debug, info, warn or error (default info)\n"
    "\n"
    "access control and limits against abuse (docs/security.md):\n"
    "  --auth-tokens FILE          bearer tokens, one a line (or sha256:HEX); every endpoint\n"
    "                              but /livez then needs one; reloaded on SIGHUP. Without it\n"
    "                              the daemon listens on loopback addresses only\n"
    "  --insecure-no-auth          allow a non-loopback --listen without --auth-tokens\n"
    "  --metrics-token FILE        tokens (as in --auth-tokens) that alone may read /metrics;\n"
    "                              without it, with --auth-tokens /metrics is loopback only\n"
    "  --tls-cert FILE             serve HTTPS with this PEM certificate (chain) ...\n"
    "  --tls-key FILE              ... and this PEM private key\n"
    "  --max-header-bytes N        memory for a request's line and headers (default 32768);\n"
    "                              beyond, 431\n"
    "  --rate-limit R              requests a second per client (token, or address without\n"
    "                              auth; default 20; 0: none); beyond, 429 with Retry-After\n"
    "  --rate-burst N              requests at once after an idle spell (default 40)\n"
    "  --max-streams-per-client N  open event streams per client (default 8; 0: none)\n"
    "  --max-muscles N             muscles per job, 1-64 (default 64); beyond, 422\n"
    "  --max-intervals N           discretization.intervals per job (default 20000)\n"
    "  --max-horizon-s S           horizon_s per job (default 3600)\n"
    "  --max-time-limit-s S        solver.time_limit_s a job may ask for (default 600);\n"
    "                              beyond, 422 (--job-time-limit-s caps what is accepted)\n"
    "  --max-output-values N       samples x muscles of a job's result (default 250000);\n"
    "                              beyond, 422\n"
    "  --max-phases N              phases of load.profile per job, 1-256 (default 64);\n"
    "                              beyond, 422\n"
    "  --max-variants N            variants of a sweep (POST /v1/sweeps), 1-1000 (default\n"
    "                              100); beyond, 413\n"
    "\n"
    "the job store (docs/operations.md, Job store):\n"
    "  --data-dir DIR              the job store (SQLite); created if missing (default\n"
    "                              $STATE_DIRECTORY under systemd, else ./myoshare-data)\n"
    "  --store URL                 keep the jobs in PostgreSQL instead: a connection string,\n"
    "                              postgresql://[user@][host][:port][/dbname][?...] or\n"
    "                              keyword=value pairs; what it omits comes from the PG*\n"
    "                              environment variables (postgresql:// alone: all of them).\n"
    "                              Put the password in ~/.pgpass or PGPASSFILE, not here\n"
    "  --lease-s S                 PostgreSQL (several daemons share its queue): a running\n"
    "                              job's lease, renewed every second; a daemon silent for S\n"
    "                              loses its jobs to the others (default 15)\n"
    "  --max-attempts N            starts of a job whose worker or daemon died before it is\n"
    "                              failed with reason attempts_exhausted (default 3)\n"
    "  --retain-days D             finished jobs are deleted D days after they finished\n"
    "                              (default 7)\n"
    "  --retain-jobs N             finished jobs kept in the store at most (default 10000)\n"
    "\n"
    "the planning page at / and other front-ends (docs/operations.md, The planning page):\n"
    "  --asset-dir DIR             where the page's charting library (Debian's libjs-dygraphs)\n"
    "                              is (default " MYO_ASSET_DIR ")\n"
    "  --cors-origin ORIGIN        let the pages of ORIGIN (scheme://host[:port]) call the API\n"
    "                              from a browser; repeatable (default: no other origin)\n"
    "  -h, --help                  this help\n"
    "  --version                   print the version\n"
    "\n"
    "signals: SIGTERM or SIGINT drains and exits 0; SIGHUP reloads --auth-tokens.\n"
    "exit status: 0 after a drain, 1 when the daemon cannot start, 2 for a usage error.\n";

static int usage_error(const char *what, const char *arg)
{
    fprintf(stderr, "myoshared: %s%s%s\n\n%s", what, arg != NULL ? " " : "", arg != NULL ? arg : "",
            usage);
    return EXIT_USAGE;
}

static bool parse_long(const char *s, long lo, long hi, long *out)
{
    if (s == NULL || *s == '\0')
        return false;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi)
        return false;
    *out = v;
    return true;
}

static bool parse_double(const char *s, double lo, double hi, double *out)
{
    if (s == NULL || *s == '\0')
        return false;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno != 0 || *end != '\0' || !isfinite(v) || v < lo || v > hi)
        return false;
    *out = v;
    return true;
}

/* The options of issue #4 (access control, limits). */
static bool parse_access_option(const char *name, const char *value, struct options *o)
{
    long v = 0;
    bool ok = true;
    if (strcmp(name, "--auth-tokens") == 0)
        o->auth_tokens = value;
    else if (strcmp(name, "--metrics-token") == 0)
        o->metrics_token = value;
    else if (strcmp(name, "--max-output-values") == 0)
        ok = parse_long(value, 1, 1000000000L, &o->limits.max_output_values);
    else if (strcmp(name, "--tls-cert") == 0)
        o->tls_cert = value;
    else if (strcmp(name, "--tls-key") == 0)
        o->tls_key = value;
    else if (strcmp(name, "--max-header-bytes") == 0)
        ok = parse_long(value, 1024, 1 << 24, &o->max_header_bytes);
    else if (strcmp(name, "--rate-limit") == 0)
        ok = parse_double(value, 0, 1e6, &o->rate_limit);
    else if (strcmp(name, "--rate-burst") == 0)
        ok = parse_double(value, 1, 1e6, &o->rate_burst);
    else if (strcmp(name, "--max-streams-per-client") == 0)
        ok = parse_long(value, 0, 100000, &o->max_streams);
    else if (strcmp(name, "--max-muscles") == 0) {
        ok = parse_long(value, 1, MYO_MUSCLES_MAX, &v);
        o->limits.max_muscles = (int)v;
    } else if (strcmp(name, "--max-intervals") == 0) {
        ok = parse_long(value, 2, 10000000, &v);
        o->limits.max_intervals = (int)v;
    } else if (strcmp(name, "--max-horizon-s") == 0)
        ok = parse_double(value, 0.001, 1e7, &o->limits.max_horizon_s);
    else if (strcmp(name, "--max-time-limit-s") == 0)
        ok = parse_double(value, 0.001, 86400, &o->limits.max_time_limit_s);
    else if (strcmp(name, "--max-phases") == 0) {
        ok = parse_long(value, 1, MYO_PHASES_MAX, &v);
        o->limits.max_phases = (int)v;
    }
    return ok;
}

/* A CORS origin as browsers send it: http or https, a host, maybe a port; no path, no
 * trailing slash (an Origin header never has one, so such a value would match nothing). */
static bool origin_valid(const char *s)
{
    const char *host = strncmp(s, "http://", 7) == 0    ? s + 7
                       : strncmp(s, "https://", 8) == 0 ? s + 8
                                                        : NULL;
    if (host == NULL || *host == '\0' || strlen(s) > 255)
        return false;
    for (const char *p = host; *p != '\0'; p++)
        if (*p <= ' ' || *p > '~' || strchr("/?#@\\", *p) != NULL)
            return false;
    return true;
}

static bool parse_page_option(const char *name, const char *value, struct options *o)
{
    if (strcmp(name, "--asset-dir") == 0) {
        o->asset_dir = value;
        return *value != '\0';
    }
    if (o->n_cors >= CORS_ORIGINS_MAX || !origin_valid(value))
        return false;
    o->cors_origins[o->n_cors++] = value;
    o->cors_origins[o->n_cors] = NULL;
    return true;
}

/* A whole (small) file as a NUL-terminated string: TLS certificate and key. */
static char *read_small_file(const char *path, struct myo_error *err)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        myo_error_set(err, MYO_E_INVALID, "", "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    size_t cap = 1 << 20, len = 0;
    char *buf = malloc(cap + 1);
    if (buf != NULL)
        len = fread(buf, 1, cap + 1, f);
    bool bad = ferror(f) != 0;
    fclose(f);
    if (buf == NULL || bad || len > cap || len == 0) {
        myo_error_set(err, MYO_E_INVALID, "", "cannot read %s: %s", path,
                      buf == NULL ? "out of memory"
                      : bad       ? "read error"
                      : len == 0  ? "empty file"
                                  : "larger than 1 MiB");
        free(buf);
        return NULL;
    }
    buf[len] = '\0';
    if (strstr(buf, "-----BEGIN ") == NULL) {
        myo_error_set(err, MYO_E_INVALID, "", "%s is not a PEM file (no -----BEGIN line)", path);
        free(buf);
        return NULL;
    }
    return buf;
}

static void reload_tokens(struct myo_auth *auth, const char *path)
{
    if (auth == NULL) {
        myo_log(MYO_LOG_INFO, "SIGHUP ignored (no --auth-tokens to reload)");
        return;
    }
    struct myo_error err;
    myo_error_clear(&err);
    int count = 0;
    struct myo_log_line l;
    if (myo_auth_reload(auth, &count, &err) == MYO_OK) {
        myo_log_begin(&l, MYO_LOG_INFO, "auth tokens reloaded");
        myo_log_str(&l, "path", path);
        myo_log_int(&l, "tokens", count);
    } else {
        myo_log_begin(&l, MYO_LOG_ERROR, "auth tokens not reloaded: the previous set stays");
        myo_log_str(&l, "error", err.message);
        myo_log_int(&l, "tokens", myo_auth_count(auth));
    }
    myo_log_end(&l);
}

/* Parses argv into o; returns -1 to go on, or an exit status. */
static int parse_options(int argc, char **argv, struct options *o)
{
    for (int i = 1; i < argc; i++) {
        char name[64];
        const char *arg = argv[i];
        const char *value = NULL;
        const char *eq = strchr(arg, '=');
        if (strncmp(arg, "--", 2) == 0 && eq != NULL) {
            snprintf(name, sizeof name, "%.*s", (int)(eq - arg), arg);
            value = eq + 1;
        } else {
            snprintf(name, sizeof name, "%s", arg);
        }
        if (strcmp(name, "-h") == 0 || strcmp(name, "--help") == 0) {
            fputs(usage, stdout);
            return EXIT_OK;
        }
        if (strcmp(name, "--version") == 0) {
            printf("myoshared %s\n", MYO_VERSION);
            return EXIT_OK;
        }
        if (strcmp(name, "--insecure-no-auth") == 0 && value == NULL) {
            o->insecure_no_auth = true;
            continue;
        }
        static const char *const takes_value[] = {"--listen",           "--port-file",
                                                  "--workers",          "--queue-size",
                                                  "--max-body-bytes",   "--job-time-limit-s",
                                                  "--kill-grace-s",     "--connection-timeout-s",
                                                  "--max-connections",  "--max-connections-per-ip",
                                                  "--heartbeat-s",      "--grace-s",
                                                  "--max-jobs",         "--max-jobs-bytes",
                                                  "--metrics-token",    "--max-output-values",
                                                  "--max-events",       "--worker-nice",
                                                  "--log-level",        "--auth-tokens",
                                                  "--tls-cert",         "--tls-key",
                                                  "--max-header-bytes", "--rate-limit",
                                                  "--rate-burst",       "--max-streams-per-client",
                                                  "--max-muscles",      "--max-intervals",
                                                  "--max-horizon-s",    "--max-time-limit-s",
                                                  "--data-dir",         "--store",
                                                  "--max-attempts",     "--retain-days",
                                                  "--retain-jobs",      "--asset-dir",
                                                  "--cors-origin",      NULL};
        bool known = strcmp(name, "--max-phases") == 0 || /* take a value too */
                     strcmp(name, "--lease-s") == 0 ||    /* issue 21, beside the table */
                     strcmp(name, "--max-variants") == 0; /* issue 19 */
        for (int k = 0; takes_value[k] != NULL; k++)
            known = known || strcmp(name, takes_value[k]) == 0;
        if (!known)
            return usage_error("unknown option", arg);
        if (value == NULL) {
            if (i + 1 >= argc)
                return usage_error("missing value for", name);
            value = argv[++i];
        }
        bool ok = true;
        if (strcmp(name, "--listen") == 0)
            o->listen = value;
        else if (strcmp(name, "--port-file") == 0)
            o->port_file = value;
        else if (strcmp(name, "--workers") == 0)
            ok = parse_long(value, 1, MYO_POOL_WORKERS_MAX, &o->workers);
        else if (strcmp(name, "--queue-size") == 0)
            ok = parse_long(value, 1, 1000000, &o->queue_size);
        else if (strcmp(name, "--max-body-bytes") == 0)
            ok = parse_long(value, 1, (long)1 << 30, &o->max_body_bytes);
        else if (strcmp(name, "--job-time-limit-s") == 0)
            ok = parse_double(value, 0.001, 86400, &o->job_time_limit_s);
        else if (strcmp(name, "--kill-grace-s") == 0)
            ok = parse_double(value, 0, 3600, &o->kill_grace_s);
        else if (strcmp(name, "--connection-timeout-s") == 0)
            ok = parse_long(value, 1, 86400, &o->connection_timeout_s);
        else if (strcmp(name, "--max-connections") == 0)
            ok = parse_long(value, 1, 100000, &o->max_connections);
        else if (strcmp(name, "--max-connections-per-ip") == 0)
            ok = parse_long(value, 0, 100000, &o->max_per_ip);
        else if (strcmp(name, "--heartbeat-s") == 0)
            ok = parse_double(value, 0.05, 3600, &o->heartbeat_s);
        else if (strcmp(name, "--grace-s") == 0)
            ok = parse_double(value, 0, 86400, &o->grace_s);
        else if (strcmp(name, "--max-jobs") == 0)
            ok = parse_long(value, 1, 10000000, &o->max_jobs);
        else if (strcmp(name, "--max-jobs-bytes") == 0)
            ok = parse_long(value, 1 << 20, LONG_MAX, &o->max_jobs_bytes);
        else if (strcmp(name, "--max-events") == 0)
            ok = parse_long(value, 16, 10000000, &o->max_events);
        else if (strcmp(name, "--worker-nice") == 0)
            ok = parse_long(value, 0, 19, &o->worker_nice);
        else if (strcmp(name, "--data-dir") == 0)
            ok = *(o->data_dir = value) != '\0';
        else if (strcmp(name, "--store") == 0)
            ok = myo_store_url_is_pg(o->store_url = value);
        else if (strcmp(name, "--max-attempts") == 0)
            ok = parse_long(value, 1, 100, &o->max_attempts);
        else if (strcmp(name, "--retain-days") == 0)
            ok = parse_double(value, 0.00001, 36500, &o->retain_days);
        else if (strcmp(name, "--retain-jobs") == 0)
            ok = parse_long(value, 1, 100000000, &o->retain_jobs);
        else if (strcmp(name, "--lease-s") == 0)
            ok = parse_double(value, 3, 3600, &o->lease_s);
        else if (strcmp(name, "--max-variants") == 0)
            ok = parse_long(value, 1, MYO_SWEEP_VARIANTS_CEILING, &o->max_variants);
        else if (strcmp(name, "--log-level") == 0) {
            ok = myo_log_parse_level(value, &o->log_level);
            o->log_level_name = value;
        } else if (strcmp(name, "--asset-dir") == 0 || strcmp(name, "--cors-origin") == 0)
            ok = parse_page_option(name, value, o);
        else
            ok = parse_access_option(name, value, o);
        if (!ok) {
            char what[96];
            snprintf(what, sizeof what, "invalid value for %s:", name);
            return usage_error(what, value);
        }
    }
    return -1;
}

/* The hidden worker mode: myoshared --worker [--nice N] [--log-level L]. */
static int worker_mode(int argc, char **argv)
{
    for (int i = 2; i + 1 < argc; i += 2) {
        long nice_value;
        enum myo_log_level level;
        if (strcmp(argv[i], "--nice") == 0 && parse_long(argv[i + 1], 0, 19, &nice_value) &&
            nice_value > 0)
            setpriority(PRIO_PROCESS, 0, (int)nice_value);
        else if (strcmp(argv[i], "--log-level") == 0 && myo_log_parse_level(argv[i + 1], &level))
            myo_log_set_level(level);
    }
    return myo_worker_main(0, 3) == 0 ? EXIT_OK : EXIT_FAIL;
}

static bool write_port_file(const char *path, int port)
{
    char tmp[PATH_MAX];
    if (snprintf(tmp, sizeof tmp, "%s.%ld.tmp", path, (long)getpid()) >= (int)sizeof tmp)
        return false;
    FILE *f = fopen(tmp, "w");
    if (f == NULL)
        return false;
    bool ok = fprintf(f, "%d\n", port) > 0;
    ok = fclose(f) == 0 && ok;
    if (ok && rename(tmp, path) == 0)
        return true;
    unlink(tmp);
    return false;
}

static void log_error(const char *msg, const struct myo_error *err)
{
    struct myo_log_line l;
    myo_log_begin(&l, MYO_LOG_ERROR, msg);
    if (err != NULL)
        myo_log_str(&l, "error", err->message);
    myo_log_end(&l);
}

/* A stored request in today's canonical form (store.h, myo_store_rewrite_requests): decoded
 * and encoded again, which fills in the fields a later version added with their defaults;
 * NULL (left as it is) when it no longer decodes. */
static char *canonical_today(void *user, const char *request, size_t len)
{
    (void)user;
    struct myo_problem *pb = malloc(sizeof *pb);
    struct myo_error_list *errors = malloc(sizeof *errors);
    char *out = NULL;
    struct myo_limits ceiling; /* it was accepted under the limits of its day */
    myo_limits_ceiling(&ceiling);
    if (pb != NULL && errors != NULL &&
        myo_codec_decode_request(request, len, &ceiling, pb, errors) == MYO_OK) {
        struct myo_error err;
        out = myo_codec_encode_request(pb, &err);
    }
    free(pb);
    free(errors);
    return out;
}

int main(int argc, char **argv)
{
    /* MUMPS orders the KKT matrix with SCOTCH, whose threads make the ordering, and so the
     * iterates, differ from run to run (myoshare/solve.h). One SCOTCH thread makes every solve
     * reproducible, and the same as `myoshare solve`; a value set by the user wins. Set while
     * the process has one thread; the workers inherit it through exec. */
    setenv("SCOTCH_PTHREAD_NUMBER", "1", 0);
    if (argc >= 2 && strcmp(argv[1], "--worker") == 0)
        return worker_mode(argc, argv);

    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    struct options o = {
        .listen = "127.0.0.1:8080",
        .workers = cpus >= 1 ? (cpus > MYO_POOL_WORKERS_MAX ? MYO_POOL_WORKERS_MAX : cpus) : 1,
        .queue_size = 64,
        .max_body_bytes = 1 << 20,
        .job_time_limit_s = 600,
        .kill_grace_s = 5,
        .connection_timeout_s = 30,
        .max_connections = 512,
        .max_per_ip = 256,
        .heartbeat_s = 15,
        .grace_s = 30,
        .max_jobs = 1000,
        .max_jobs_bytes = 256L << 20,
        .max_events = 1000,
        .max_variants = MYO_SWEEP_VARIANTS_DEFAULT,
        .worker_nice = 0,
        .log_level = MYO_LOG_INFO,
        .log_level_name = "info",
        .max_header_bytes = 32768,
        .rate_limit = 20,
        .rate_burst = 40,
        .max_streams = 8,
        .data_dir = getenv("STATE_DIRECTORY") != NULL && *getenv("STATE_DIRECTORY") != '\0'
                        ? getenv("STATE_DIRECTORY")
                        : "./myoshare-data",
        .max_attempts = 3,
        .retain_days = 7,
        .retain_jobs = 10000,
        .lease_s = 15,
    };
    myo_limits_default(&o.limits);
    int rc = parse_options(argc, argv, &o);
    if (rc >= 0)
        return rc;
    myo_log_set_level(o.log_level);

    /* before any thread: the mask is inherited by every thread (workers reset theirs) */
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set, NULL);
    signal(SIGPIPE, SIG_IGN);

    static char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n <= 0) {
        myo_log(MYO_LOG_ERROR, "cannot find the daemon's own binary (/proc/self/exe)");
        return EXIT_FAIL;
    }
    exe[n] = '\0';
    char nice_text[8];
    snprintf(nice_text, sizeof nice_text, "%ld", o.worker_nice);
    const char *worker_argv[] = {exe,           "--worker",       "--nice", nice_text,
                                 "--log-level", o.log_level_name, NULL};

    struct myo_store *store = NULL;
    struct myo_jobs *jobs = NULL;
    struct myo_pool *pool = NULL;
    struct myo_sweeps *sweeps = NULL;
    struct myo_http *http = NULL;
    struct myo_auth *auth = NULL, *metrics_auth = NULL;
    char *tls_cert = NULL, *tls_key = NULL;
    struct myo_error err;
    myo_error_clear(&err);
    rc = EXIT_FAIL;
    if (o.auth_tokens != NULL && myo_auth_new(o.auth_tokens, &auth, &err) != MYO_OK) {
        log_error("cannot load the auth tokens", &err);
        goto out;
    }
    if (o.metrics_token != NULL && myo_auth_new(o.metrics_token, &metrics_auth, &err) != MYO_OK) {
        log_error("cannot load the metrics token", &err);
        goto out;
    }
    if ((o.tls_cert != NULL) != (o.tls_key != NULL)) {
        myo_log(MYO_LOG_ERROR, "--tls-cert and --tls-key go together");
        goto out;
    }
    if (o.tls_cert != NULL && ((tls_cert = read_small_file(o.tls_cert, &err)) == NULL ||
                               (tls_key = read_small_file(o.tls_key, &err)) == NULL)) {
        log_error("cannot load the TLS certificate or key", &err);
        goto out;
    }
    /* ---- durability: the store, then the jobs it holds, before any worker runs ---- */
    struct myo_store_config sc = {o.data_dir, o.store_url};
    if (myo_store_open(&sc, &store, &err) != MYO_OK) {
        log_error("cannot open the job store", &err);
        fprintf(stderr, "myoshared: %s\n", err.message);
        goto out;
    }
    {
        long rewritten = 0;
        if (myo_store_rewrite_requests(store, canonical_today, NULL, &rewritten, &err) != MYO_OK) {
            log_error("cannot bring the stored requests to today's canonical form", &err);
            fprintf(stderr, "myoshared: %s\n", err.message);
            goto out;
        }
        if (rewritten > 0) {
            struct myo_log_line l;
            myo_log_begin(&l, MYO_LOG_INFO, "stored requests brought to today's canonical form");
            myo_log_int(&l, "jobs", rewritten);
            myo_log_end(&l);
        }
    }
    struct myo_jobs_config jc = {(int)o.queue_size,
                                 (int)o.max_jobs,
                                 (int)o.max_events,
                                 store,
                                 (int)o.max_attempts,
                                 o.retain_days * 86400.0,
                                 o.retain_jobs,
                                 (size_t)o.max_jobs_bytes,
                                 o.lease_s};
    if (myo_jobs_new(&jc, &jobs) != MYO_OK) {
        myo_log(MYO_LOG_ERROR, "out of memory");
        goto out;
    }
    {
        long nq = 0, nr = 0, nf = 0;
        if (myo_jobs_recover(jobs, &nq, &nr, &nf, &err) != MYO_OK) {
            log_error("cannot recover the jobs of the store", &err);
            fprintf(stderr, "myoshared: %s\n", err.message);
            goto out;
        }
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "job store open");
        myo_log_str(&l, "path", myo_store_location(store));
        myo_log_int(&l, "queued", nq);
        myo_log_int(&l, "requeued", nr);
        myo_log_int(&l, "failed", nf);
        if (myo_jobs_daemon_id(jobs) != NULL) {
            /* several daemons share this queue: this one's name in the store (lease_owner) */
            myo_log_str(&l, "daemon", myo_jobs_daemon_id(jobs));
            myo_log_num(&l, "lease_s", o.lease_s);
        }
        myo_log_end(&l);
    }
    /* ---- end durability ---- */
    /* sweeps (issue #19): before the pool, which must never get a recovered sweep. Two
     * children per worker keep every worker busy while one sweep runs */
    struct myo_sweeps_config swc = {(int)(2 * o.workers), (int)o.max_events, 0};
    if (myo_sweeps_new(jobs, &swc, &sweeps) != MYO_OK) {
        myo_log(MYO_LOG_ERROR, "cannot start the sweeps' runner");
        goto out;
    }
    struct myo_pool_config pc = {(int)o.workers, o.kill_grace_s, exe, worker_argv};
    if (myo_pool_start(&pc, jobs, &pool, &err) != MYO_OK) {
        log_error("cannot start the worker pool", &err);
        goto out;
    }
    myo_jobs_set_notify(jobs, myo_pool_wake, pool);
    struct myo_http_config hc = {o.listen,
                                 (unsigned)o.connection_timeout_s,
                                 (unsigned)o.max_connections,
                                 (unsigned)o.max_per_ip,
                                 (size_t)o.max_body_bytes,
                                 o.job_time_limit_s,
                                 o.heartbeat_s,
                                 MYO_VERSION,
                                 auth,
                                 o.insecure_no_auth,
                                 tls_cert,
                                 tls_key,
                                 (size_t)o.max_header_bytes,
                                 {o.rate_limit, o.rate_burst, (int)o.max_streams},
                                 o.limits,
                                 metrics_auth,
                                 o.cors_origins,
                                 o.asset_dir,
                                 (int)o.max_variants};
    if (myo_http_start(&hc, jobs, pool, &http, &err) != MYO_OK) {
        log_error("cannot start the HTTP server", &err);
        goto out;
    }
    int port = myo_http_port(http);
    if (o.port_file != NULL && !write_port_file(o.port_file, port)) {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_ERROR, "cannot write the port file");
        myo_log_str(&l, "path", o.port_file);
        myo_log_str(&l, "error", strerror(errno));
        myo_log_end(&l);
        goto out;
    }
    {
        /* where to reach it: the host of --listen with the port actually bound */
        char url[300];
        const char *colon = strrchr(o.listen, ':');
        int hl = colon != NULL ? (int)(colon - o.listen) : (int)strlen(o.listen);
        snprintf(url, sizeof url, "%s://%.*s:%d/", tls_cert != NULL ? "https" : "http", hl,
                 o.listen, port);
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "listening");
        myo_log_str(&l, "url", url);
        myo_log_str(&l, "listen", o.listen);
        myo_log_int(&l, "port", port);
        myo_log_int(&l, "workers", o.workers);
        myo_log_int(&l, "queue_size", o.queue_size);
        myo_log_str(&l, "version", MYO_VERSION);
        /* access control (issue #4): say how the door is locked */
        myo_log_str(&l, "auth", auth != NULL ? "bearer" : "none");
        if (auth != NULL)
            myo_log_int(&l, "tokens", myo_auth_count(auth));
        else
            myo_log_str(&l, "access",
                        myo_http_loopback(http)
                            ? "no --auth-tokens: listening on loopback only"
                            : "no --auth-tokens and --insecure-no-auth: OPEN to "
                              "the network");
        myo_log_bool(&l, "tls", tls_cert != NULL);
        /* the planning page (issue #20): url is where a person opens it */
        myo_log_str(&l, "asset_dir", myo_http_asset_dir(http));
        myo_log_int(&l, "page_bytes", (long)myo_http_page_bytes(http));
        myo_log_int(&l, "cors_origins", o.n_cors);
        myo_log_end(&l);
    }

    int sig = 0;
    double next_maintain = myo_log_mono_s() + MAINTAIN_INTERVAL_S;
    for (;;) {
        /* durability: retention and the retry of unsaved results, every MAINTAIN_INTERVAL_S */
        double wait = next_maintain - myo_log_mono_s();
        struct timespec ts = {0, 0};
        if (wait > 0) {
            ts.tv_sec = (time_t)wait;
            ts.tv_nsec = (long)((wait - (double)ts.tv_sec) * 1e9);
        }
        sig = sigtimedwait(&set, NULL, &ts);
        if (sig < 0) {
            if (errno == EAGAIN) {
                myo_jobs_maintain(jobs);
                next_maintain = myo_log_mono_s() + MAINTAIN_INTERVAL_S;
            }
            continue;
        }
        if (sig != SIGHUP)
            break;
        reload_tokens(auth, o.auth_tokens);
        if (metrics_auth != NULL)
            reload_tokens(metrics_auth, o.metrics_token);
    }
    {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "draining");
        myo_log_str(&l, "signal", sig == SIGTERM ? "SIGTERM" : "SIGINT");
        myo_log_num(&l, "grace_s", o.grace_s);
        myo_log_end(&l);
    }
    double t0 = myo_log_mono_s();
    myo_http_set_draining(http);
    myo_jobs_drain(jobs);
    myo_pool_drain(pool, o.grace_s);
    myo_sweeps_stop(sweeps); /* the sweeps not ended left queued for the next start */
    /* nothing runs now: every job is final, or left queued in the store for the next start.
     * Streams deliver what their job's log holds, then end: with the final event, or (a job
     * left for the next start) without one, which a client resumes after the restart. */
    myo_jobs_stop(jobs);
    double until = myo_log_mono_s() + STREAM_FLUSH_WAIT_S;
    while (myo_http_streams(http) > 0 && myo_log_mono_s() < until)
        usleep(10000);
    rc = EXIT_OK;
    {
        struct myo_log_line l;
        myo_log_begin(&l, MYO_LOG_INFO, "drained");
        myo_log_num(&l, "duration_ms", (myo_log_mono_s() - t0) * 1e3);
        myo_log_int(&l, "streams_open", myo_http_streams(http));
        myo_log_end(&l);
    }
out:
    if (jobs != NULL)
        myo_jobs_stop(jobs);
    myo_http_stop(http);
    myo_pool_stop(pool);
    myo_sweeps_free(sweeps);
    myo_jobs_free(jobs);
    myo_auth_free(auth);
    myo_auth_free(metrics_auth);
    free(tls_cert);
    if (tls_key != NULL) {
        memset(tls_key, 0, strlen(tls_key));
        free(tls_key);
    }
    myo_store_close(store);
    if (rc == EXIT_OK)
        myo_log(MYO_LOG_INFO, "stopped");
    return rc;
}
