/* tests/bench/bench_solve.c — solve times on the paper scenario, for people to read.
 *
 * Each case runs in a fresh child process (so peak RSS is per case and no solve sees another's
 * MUMPS state) and reports wall and CPU time, Ipopt iterations, time per iteration, the
 * objective, both Table 2 indices, the continuous-time moment error from the verification and
 * peak RSS. Prints a table; with --json FILE also writes the rows as JSON lines.
 *
 *   bench_solve [--json FILE] [--quick]
 *   bench_solve --table2     the Table 2 comparison of docs/reproduction.md, as markdown
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "myoshare/solve.h"

struct bench_case {
    const char *objective;
    enum myo_objective_kind kind;
    enum myo_method method;
    double horizon_s;
    int intervals;
};

struct row {
    int status, iterations, intervals;
    double wall_s, cpu_s, objective, fatigue_s, activation_s, rel_err, endurance;
    double mean_a[3]; /* time-averaged activation of the first three muscles */
};

static void run_case(const struct bench_case *c, struct row *out)
{
    struct myo_problem p;
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &p);
    p.objective.kind = c->kind;
    p.horizon_s = c->horizon_s;
    p.discretization.method = c->method;
    p.discretization.intervals = c->intervals;
    p.solver.time_limit_s = 600;
    struct myo_result r;
    struct myo_error e;
    clock_t c0 = clock();
    memset(out, 0, sizeof *out);
    if (myo_solve(&p, NULL, &r, &e) != MYO_OK) {
        out->status = -1;
        return;
    }
    out->cpu_s = (double)(clock() - c0) / CLOCKS_PER_SEC;
    out->status = (int)r.solver.status;
    out->iterations = r.solver.iterations;
    out->intervals = r.solver.intervals;
    out->wall_s = r.solver.wall_time_s;
    out->objective = r.solver.objective;
    out->fatigue_s = r.indices.fatigue_s;
    out->activation_s = r.indices.activation_s;
    out->rel_err = r.verification.max_relative_moment_error;
    out->endurance = r.endurance_reached ? r.endurance_s : -1.0;
    for (int i = 0; i < 3 && i < r.n_muscles; i++) {
        double sum = 0.0;
        for (int j = 0; j < r.n_samples; j++)
            sum += r.muscles[i].activation[j];
        out->mean_a[i] = sum / r.n_samples;
    }
    myo_result_deinit(&r);
}

/* runs one case in a child process; returns 0 and fills row and peak RSS (MiB) */
static int run_isolated(const struct bench_case *c, struct row *r, double *rss_mib)
{
    int fds[2];
    if (pipe(fds) != 0)
        return -1;
    fflush(stdout); /* or the child inherits and repeats what is buffered */
    pid_t pid = fork();
    if (pid == 0) {
        struct row cr;
        run_case(c, &cr);
        ssize_t w = write(fds[1], &cr, sizeof cr);
        _exit(w == (ssize_t)sizeof cr ? 0 : 1);
    }
    close(fds[1]);
    memset(r, 0, sizeof *r);
    ssize_t got = read(fds[0], r, sizeof *r);
    close(fds[0]);
    struct rusage ru;
    int st = 0;
    wait4(pid, &st, 0, &ru);
    *rss_mib = (double)ru.ru_maxrss / 1024.0;
    return got == (ssize_t)sizeof *r && r->status >= 0 ? 0 : -1;
}

static int table2(void)
{
    static const double horizons[] = {5.0, 10.0, 20.0, 24.0};
    static const enum myo_method methods[] = {MYO_METHOD_COLLOCATION, MYO_METHOD_FOURIER};
    printf("| method | horizon [s] | objective | status | iterations | sum int Mf^3 dt [s] | "
           "sum int a^3 dt [s] | mean a BIC / BRA / BRD | cont. moment error |\n");
    printf("|---|---|---|---|---|---|---|---|---|\n");
    for (int m = 0; m < 2; m++) {
        for (int h = 0; h < 4; h++) {
            for (int o = 0; o < 2; o++) {
                struct bench_case c = {o == 0 ? "activation" : "fatigue",
                                       o == 0 ? MYO_OBJECTIVE_ACTIVATION : MYO_OBJECTIVE_FATIGUE,
                                       methods[m], horizons[h], 300};
                struct row r;
                double rss;
                if (run_isolated(&c, &r, &rss) != 0) {
                    printf("| %s | %g | %s | failed | | | | | |\n", myo_method_str(methods[m]),
                           horizons[h], c.objective);
                    continue;
                }
                printf("| %s | %g | %s | %s | %d | %.4f | %.3f | %.2f / %.2f / %.2f | %.2g |\n",
                       myo_method_str(methods[m]), horizons[h], c.objective,
                       myo_outcome_str((enum myo_outcome)r.status), r.iterations, r.fatigue_s,
                       r.activation_s, r.mean_a[0], r.mean_a[1], r.mean_a[2], r.rel_err);
                fflush(stdout);
            }
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *json_path = NULL;
    int quick = 0;
    setenv("SCOTCH_PTHREAD_NUMBER", "1", 0); /* reproducible orderings (solve.h) */
    myo_host_tune_allocator();               /* as the programs do (solve.h) */
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--json") == 0 && a + 1 < argc)
            json_path = argv[++a];
        else if (strcmp(argv[a], "--quick") == 0)
            quick = 1;
        else if (strcmp(argv[a], "--table2") == 0)
            return table2();
    }
    static const int grids[] = {100, 300, 1000, 3000};
    struct bench_case cases[64];
    int nc = 0;
    for (int g = 0; g < (quick ? 2 : 4); g++) {
        cases[nc++] = (struct bench_case){"activation", MYO_OBJECTIVE_ACTIVATION,
                                          MYO_METHOD_COLLOCATION, 20.0, grids[g]};
        cases[nc++] = (struct bench_case){"fatigue", MYO_OBJECTIVE_FATIGUE, MYO_METHOD_COLLOCATION,
                                          20.0, grids[g]};
    }
    cases[nc++] = (struct bench_case){"activation", MYO_OBJECTIVE_ACTIVATION,
                                      MYO_METHOD_COLLOCATION, 10.0, 300};
    cases[nc++] =
        (struct bench_case){"fatigue", MYO_OBJECTIVE_FATIGUE, MYO_METHOD_COLLOCATION, 10.0, 300};
    cases[nc++] =
        (struct bench_case){"fatigue", MYO_OBJECTIVE_FATIGUE, MYO_METHOD_COLLOCATION, 24.0, 300};
    cases[nc++] =
        (struct bench_case){"fatigue", MYO_OBJECTIVE_FATIGUE, MYO_METHOD_COLLOCATION, 30.0, 300};
    cases[nc++] = (struct bench_case){"static_activation", MYO_OBJECTIVE_STATIC,
                                      MYO_METHOD_COLLOCATION, 20.0, 300};
    cases[nc++] =
        (struct bench_case){"activation", MYO_OBJECTIVE_ACTIVATION, MYO_METHOD_FOURIER, 20.0, 300};
    cases[nc++] =
        (struct bench_case){"fatigue", MYO_OBJECTIVE_FATIGUE, MYO_METHOD_FOURIER, 20.0, 300};

    FILE *json = json_path != NULL ? fopen(json_path, "w") : NULL;
    printf("%-18s %-11s %7s %6s %-15s %6s %8s %8s %9s %9s %9s %8s %8s %8s\n", "objective", "method",
           "horizon", "N", "status", "iter", "wall_s", "cpu_s", "ms/iter", "int_Mf3", "int_a3",
           "cont_err", "endur_s", "rss_MiB");
    for (int k = 0; k < nc; k++) {
        const struct bench_case *c = &cases[k];
        struct row r;
        double rss;
        if (run_isolated(c, &r, &rss) != 0) {
            printf("%-18s case %d failed\n", c->objective, k);
            continue;
        }
        const char *status = myo_outcome_str((enum myo_outcome)r.status);
        printf("%-18s %-11s %7.1f %6d %-15s %6d %8.3f %8.3f %9.2f %9.5f %9.4f %8.2e %8.2f %8.1f\n",
               c->objective, myo_method_str(c->method), c->horizon_s, c->intervals, status,
               r.iterations, r.wall_s, r.cpu_s,
               r.iterations > 0 ? 1e3 * r.wall_s / r.iterations : 0.0, r.fatigue_s, r.activation_s,
               r.rel_err, r.endurance, rss);
        fflush(stdout);
        if (json != NULL)
            fprintf(json,
                    "{\"objective\":\"%s\",\"method\":\"%s\",\"horizon_s\":%g,\"intervals\":%d,"
                    "\"final_intervals\":%d,\"status\":\"%s\",\"iterations\":%d,\"wall_s\":%.6f,"
                    "\"cpu_s\":%.6f,\"objective_value\":%.10g,\"fatigue_s\":%.10g,"
                    "\"activation_s\":%.10g,\"continuous_rel_error\":%.3e,\"endurance_s\":%g,"
                    "\"peak_rss_mib\":%.1f}\n",
                    c->objective, myo_method_str(c->method), c->horizon_s, c->intervals,
                    r.intervals, status, r.iterations, r.wall_s, r.cpu_s, r.objective, r.fatigue_s,
                    r.activation_s, r.rel_err, r.endurance, rss);
    }
    if (json != NULL)
        fclose(json);
    return 0;
}
