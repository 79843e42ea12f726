#!/bin/bash
# tests/bench/sweep_service.sh — tests/bench/sweep20.json (the paper scenario, 20 variants) as
# one POST /v1/sweeps to myoshared with --workers 1 and --workers 2, alternated REPS times, and
# the ratio of the times from the submission to the sweep's end (issue #19 asks at most 0.55 on
# 2 workers). Each run has a fresh daemon and data directory on 127.0.0.1 (port 0). Prints one
# line per run: workers, wall time, the sum of the variants' solver wall times, the load
# average when the run started, the daemon's own CPU time (its threads: HTTP, supervisor,
# sweeps' runner, store commits) and its workers' during the sweep, and the idle time between
# the variants (the sum over the variants of the time from a variant's job's end to the start
# of the next job on a free worker, from the jobs' started_at and finished_at: the overhead
# outside the solves, robust to a busy machine's noise); then the medians and their ratio. The CLI's counterpart is
# sweep_speedup.sh.
#
# With --once N: one run on N workers only (for farm-bench's pairwise --vs, which times the
# whole script, the daemon's start and stop included).
#
# usage: sweep_service.sh MYOSHARED SOURCE_ROOT [REPS | --once N]   (docs/performance.md,
#        "Sweeps through the service")
set -u
myoshared=$1
root=$2
reps=${3:-3}
once=${4:-0}
exec /usr/bin/python3 - "$myoshared" "$root/tests/bench/sweep20.json" "$reps" "$once" <<'PY'
import datetime, json, os, shutil, statistics, subprocess, sys, tempfile, time, urllib.request

exe, sweep_path = sys.argv[1], sys.argv[2]
once = int(sys.argv[4]) if sys.argv[3] == "--once" else 0
reps = 1 if once else int(sys.argv[3])
body = open(sweep_path, "rb").read()


def cpu_s(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def workers_of(pid):
    kids = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        kids += open(f"/proc/{pid}/task/{tid}/children").read().split()
    return kids


def ts(text):
    return datetime.datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def idle_s(spans, workers):
    """Sum of the gaps from a job's end to the next start, on as many workers as there are."""
    free = [spans[0][0]] * workers  # when each worker became free
    idle = 0.0
    for start, end in sorted(spans):
        w = min(range(workers), key=lambda i: free[i])
        idle += max(0.0, start - free[w]) if free[w] > spans[0][0] else 0.0
        free[w] = end
    return idle


def run(workers):
    tmp = tempfile.mkdtemp(prefix="myoshare-sweep-bench-")
    port_file = os.path.join(tmp, "port")
    proc = subprocess.Popen([exe, "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--data-dir", os.path.join(tmp, "data"), "--workers", str(workers),
                             "--rate-limit", "0", "--log-level", "warn"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        port = None
        while port is None and time.monotonic() < deadline:
            try:
                text = open(port_file).read()
                port = int(text) if text.endswith("\n") else None
            except (OSError, ValueError):
                time.sleep(0.02)
        base = f"http://127.0.0.1:{port}"
        while True:  # every worker up
            try:
                if urllib.request.urlopen(base + "/readyz").status == 200:
                    break
            except OSError:
                time.sleep(0.02)
        load = open("/proc/loadavg").read().split()[0]
        req = urllib.request.Request(base + "/v1/sweeps", data=body, method="POST",
                                     headers={"Content-Type": "application/json"})
        kids = workers_of(proc.pid)
        c0 = cpu_s(proc.pid), sum(cpu_s(k) for k in kids)
        t0 = time.monotonic()
        sid = json.load(urllib.request.urlopen(req))["id"]
        # the end from the sweep's event stream (NDJSON, one line per event, the final one
        # last): the client waits without polling, so on 2 workers it takes no core's time
        # from them (its 20 ms polls were 3 % of the machine in perf)
        with urllib.request.urlopen(f"{base}/v1/jobs/{sid}/events") as stream:
            for line in stream:
                if line.strip() and json.loads(line)["type"] in ("result", "failed", "cancelled"):
                    break
        wall = time.monotonic() - t0
        doc = json.load(urllib.request.urlopen(f"{base}/v1/jobs/{sid}"))
        c1 = cpu_s(proc.pid), sum(cpu_s(k) for k in kids if os.path.exists(f"/proc/{k}"))
        rows = doc["result"]["rows"]
        assert doc["status"] == "succeeded" and len(rows) == 20 and \
            all(r["status"] == "optimal" for r in rows), doc["status"]
        solves = sum(r["wall_time_s"] for r in rows)
        spans = []
        for r in rows:
            j = json.load(urllib.request.urlopen(f"{base}/v1/jobs/{r['job']}"))
            spans.append((ts(j["started_at"]), ts(j["finished_at"])))
        print(f"workers {workers}  wall {wall:.2f} s  sum of solves {solves:.2f} s  load {load}"
              f"  cpu daemon {c1[0] - c0[0]:.2f} s workers {c1[1] - c0[1]:.2f} s"
              f"  idle between variants {idle_s(spans, workers):.3f} s", flush=True)
        return wall
    finally:
        proc.terminate()
        proc.wait()
        shutil.rmtree(tmp, ignore_errors=True)


if once:
    run(once)
    sys.exit(0)
walls = {1: [], 2: []}
for _ in range(reps):
    for w in (1, 2):
        walls[w].append(run(w))
m1, m2 = statistics.median(walls[1]), statistics.median(walls[2])
print(f"median wall: workers 1 {m1:.2f} s, workers 2 {m2:.2f} s, ratio {m2 / m1:.3f}")
PY
