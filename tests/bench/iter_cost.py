#!/usr/bin/python3
"""tests/bench/iter_cost.py — the cost of one optimizer iteration against the number of muscles
(issue 22: ms per iteration at 30 muscles at most 12x that at 3, on the same grid).

Solves the growth group's generated muscle sets (tests/bench/run, growth_request()) with
`myoshare solve`, each in its own process, and prints per case the iterations, the process's
CPU seconds (user + system, from its rusage: on a shared machine steadier than the wall
clock) and wall seconds per iteration, and the ratio of CPU per iteration to that of the
fewest muscles. `fatigue` is cut at --iterations (solver.max_iterations) so that every size
does the same number; `activation` converges in 4-6 iterations and is timed whole, set-up
included (as the benchmark's "ms / iter" column). Each case runs --repeat times, alternating,
and the smallest CPU time counts. Not a test: nothing here asserts a time.

Usage:
  tests/bench/iter_cost.py [--build DIR] [--muscles 3,10,30] [--horizon 20]
                           [--objectives activation,fatigue] [--iterations 60] [--repeat 2]
                           [--linear-solver auto|frontal|mumps]
"""
import argparse
import importlib.machinery
import importlib.util
import json
import os
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def bench_module():
    loader = importlib.machinery.SourceFileLoader("bench_run", os.path.join(ROOT, "tests/bench/run"))
    spec = importlib.util.spec_from_loader("bench_run", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def solve(binary, request):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(request, f)
        path = f.name
    try:
        t0 = time.monotonic()
        proc = subprocess.Popen([binary, "solve", path], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.monotonic() - t0
    finally:
        os.unlink(path)
    if status != 0:
        raise SystemExit("myoshare solve exited with status %d" % status)
    solver = json.loads(out)["solver"]
    return solver, usage.ru_utime + usage.ru_stime, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--muscles", default="3,10,30")
    ap.add_argument("--horizon", type=float, default=20.0)
    ap.add_argument("--objectives", default="activation,fatigue")
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--linear-solver", default=None)
    args = ap.parse_args()
    binary = os.path.join(args.build, "src", "myoshare")
    run = bench_module()
    muscles = [int(m) for m in args.muscles.split(",")]
    print("| objective | muscles | intervals | iterations | linear solver | CPU ms / iter | "
          "wall ms / iter | CPU ratio to %d muscles |" % muscles[0])
    print("|---|---|---|---|---|---|---|---|")
    for kind in args.objectives.split(","):
        requests = []
        for m in muscles:
            req = run.growth_request(kind, m, args.horizon)
            solver = req.setdefault("solver", {})
            if kind == "fatigue":
                solver["max_iterations"] = args.iterations
            if args.linear_solver:
                solver["linear_solver"] = args.linear_solver
            requests.append(req)
        best = [None] * len(muscles)
        for _ in range(args.repeat):
            for i, req in enumerate(requests):
                solver, cpu, wall = solve(binary, req)
                if best[i] is None or cpu < best[i][1]:
                    best[i] = (solver, cpu, wall)
        base = None
        for m, (solver, cpu, wall), req in zip(muscles, best, requests):
            iters = max(1, solver["iterations"])
            per = 1e3 * cpu / iters
            base = per if base is None else base
            print("| %s | %d | %d | %d | %s | %.2f | %.2f | %.1f |" %
                  (kind, m, req["discretization"]["intervals"], solver["iterations"],
                   solver.get("linear_solver", "?"), per, 1e3 * wall / iters, per / base))


if __name__ == "__main__":
    main()
