#!/usr/bin/python3
"""tests/bench/submit_latency.py — the cost of a durable submit: POST /v1/jobs latency.

usage: submit_latency.py MYOSHARED [N] [DATA_DIR]

Starts the daemon with one worker at nice 19 (so solves disturb the measurement little) and a
queue large enough for N jobs, submits N small jobs one after the other on one keep-alive
connection, and prints p50/p90/p99/max of the submit latency in ms, as measured by the client.
Every 202 is sent after a commit with synchronous=FULL (an fsync of the WAL). DATA_DIR picks
the file system measured (default: a temporary directory). Not part of any test suite: it
measures the disk of the machine it runs on.
"""
import http.client
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

exe = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 500
tmp = tempfile.mkdtemp(prefix="myoshared-bench-")
data = sys.argv[3] if len(sys.argv) > 3 else os.path.join(tmp, "data")
port_file = os.path.join(tmp, "port")
args = [exe, "--listen", "127.0.0.1:0", "--port-file", port_file, "--workers", "1",
        "--worker-nice", "19", "--queue-size", str(n + 10), "--log-level", "warn"]
if "--no-data-dir" not in sys.argv:
    args += ["--data-dir", data]
proc = subprocess.Popen(args, stderr=subprocess.DEVNULL)
try:
    for _ in range(500):
        if os.path.exists(port_file) and open(port_file).read().endswith("\n"):
            break
        time.sleep(0.02)
    port = int(open(port_file).read())
    body = {"preset": "elbow-flexors", "objective": {"kind": "activation"}, "horizon_s": 5,
            "discretization": {"intervals": 20}}
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    lat = []
    for i in range(n):
        b = json.dumps(dict(body, horizon_s=5 + i * 1e-3))
        t0 = time.perf_counter()
        c.request("POST", "/v1/jobs", body=b, headers={"Content-Type": "application/json"})
        r = c.getresponse()
        r.read()
        lat.append((time.perf_counter() - t0) * 1e3)
        if r.status != 202:
            sys.exit(f"submit {i}: {r.status}")
    lat.sort()
    q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))]
    print(json.dumps({"submits": n, "p50_ms": round(q(0.50), 3), "p90_ms": round(q(0.90), 3),
                      "p99_ms": round(q(0.99), 3), "max_ms": round(lat[-1], 3)}))
finally:
    proc.kill()
    proc.wait()
    shutil.rmtree(tmp, ignore_errors=True)
