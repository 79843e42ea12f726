#!/bin/bash
# tests/bench/sweep_service.sh — tests/bench/sweep20.json (the paper scenario, 20 variants) as
# one POST /v1/sweeps to myoshared with --workers 1 and --workers 2, alternated REPS times, and
# the ratio of the times from the submission to the sweep's end (issue #19 asks at most 0.55 on
# 2 workers). Each run has a fresh daemon and data directory on 127.0.0.1 (port 0). Prints one
# line per run: workers, wall time, the sum of the variants' solver wall times and the load
# average when the run started; then the medians and their ratio. The CLI's counterpart is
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
import json, os, shutil, statistics, subprocess, sys, tempfile, time, urllib.request

exe, sweep_path = sys.argv[1], sys.argv[2]
once = int(sys.argv[4]) if sys.argv[3] == "--once" else 0
reps = 1 if once else int(sys.argv[3])
body = open(sweep_path, "rb").read()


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
        t0 = time.monotonic()
        sid = json.load(urllib.request.urlopen(req))["id"]
        while True:
            doc = json.load(urllib.request.urlopen(f"{base}/v1/jobs/{sid}"))
            if doc["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.02)
        wall = time.monotonic() - t0
        rows = doc["result"]["rows"]
        assert doc["status"] == "succeeded" and len(rows) == 20 and \
            all(r["status"] == "optimal" for r in rows), doc["status"]
        solves = sum(r["wall_time_s"] for r in rows)
        print(f"workers {workers}  wall {wall:.2f} s  sum of solves {solves:.2f} s  load {load}",
              flush=True)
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
