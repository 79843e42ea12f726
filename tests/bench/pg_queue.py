#!/usr/bin/python3
"""tests/bench/pg_queue.py — several daemons on one PostgreSQL queue (issue 21): throughput and
the cost of a submit.

usage: tests/pg/pg_cluster.sh run /usr/bin/python3 tests/bench/pg_queue.py MYOSHARED [JOBS]

On the throwaway server of tests/pg/pg_cluster.sh (MYO_TEST_PG_URL), it runs JOBS (default 60)
small solves (objective activation, 5 s, 100 intervals, distinct horizons) submitted up front,
and reports jobs per second from the first submit to the last job's end:
  - one daemon x 1 worker on the PostgreSQL store,
  - two daemons x 1 worker on the same database (submits alternating between them),
  - one daemon x 2 workers (the parallelism the machine gives two workers at all), and one
    daemon x 1 and x 2 workers on SQLite,
then the latency of 300 sequential submits (p50/p99, client side) to one daemon on
PostgreSQL (the throwaway server runs with fsync=off), on SQLite in a temporary directory (a
real fsync) and on SQLite in /dev/shm (none). Each daemon's worker runs at nice
19 during the latency runs. Prints one JSON line per measurement. Not part of any test suite:
it measures the machine it runs on.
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
jobs = int(sys.argv[2]) if len(sys.argv) > 2 else 60
url = os.environ["MYO_TEST_PG_URL"]
tmp = tempfile.mkdtemp(prefix="myoshared-pgbench-")
INTERVALS = int(os.environ.get("MYO_BENCH_INTERVALS", "100"))  # the size of a "small" solve


def psql(sql):
    """sql once the schema exists (the first daemon creates it)."""
    subprocess.run(["psql", "-X", "-q", "-d", url, "-c",
                    f"DO $$ BEGIN IF to_regclass('jobs') IS NOT NULL THEN {sql}; END IF; END $$"],
                   check=True, capture_output=True)


class Daemon:
    def __init__(self, name, args, base=None):
        self.port_file = os.path.join(tmp, name + ".port")
        self.proc = subprocess.Popen(
            [exe, "--listen", "127.0.0.1:0", "--port-file", self.port_file, "--log-level",
             "warn", "--rate-limit", "0", "--queue-size", "10000",
             "--data-dir", os.path.join(base or tmp, name)] + args, stderr=subprocess.DEVNULL)
        for _ in range(1000):
            if os.path.exists(self.port_file) and open(self.port_file).read().endswith("\n"):
                break
            time.sleep(0.02)
        self.port = int(open(self.port_file).read())
        self.c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)

    def call(self, method, path, body=None):
        self.c.request(method, path, body=json.dumps(body) if body is not None else None,
                       headers={"Content-Type": "application/json"})
        r = self.c.getresponse()
        return r.status, r.read()

    def stop(self):
        self.proc.terminate()
        self.proc.wait()


def body(i):
    return {"preset": "elbow-flexors", "objective": {"kind": "activation"},
            "horizon_s": 5 + i * 1e-3, "discretization": {"intervals": INTERVALS}}


def throughput(n_daemons, workers=1, sqlite=False):
    psql("TRUNCATE jobs CASCADE")
    store = [] if sqlite else ["--store", url]
    ds = [Daemon(f"t{n_daemons}-{workers}-{sqlite}-{k}", ["--workers", str(workers)] + store)
          for k in range(n_daemons)]
    try:
        t0 = time.monotonic()
        ids = []
        for i in range(jobs):
            st, b = ds[i % n_daemons].call("POST", "/v1/jobs", body(i))
            assert st == 202, (st, b)
            ids.append(json.loads(b)["id"])
        for j in ids:
            while True:
                st, b = ds[0].call("GET", f"/v1/jobs/{j}")
                if json.loads(b)["status"] in ("succeeded", "failed", "cancelled"):
                    assert json.loads(b)["status"] == "succeeded"
                    break
                time.sleep(0.01)
        dt = time.monotonic() - t0
        print(json.dumps({"store": "sqlite" if sqlite else "postgresql",
                          "daemons": n_daemons, "workers_each": workers, "jobs": jobs,
                          "seconds": round(dt, 2), "jobs_per_s": round(jobs / dt, 2)}),
              flush=True)
        return jobs / dt
    finally:
        for d in ds:
            d.stop()


def latency(store_args, what, n=300, base=None):
    if store_args:
        psql("TRUNCATE jobs CASCADE")
    d = Daemon("lat-" + what, ["--workers", "1", "--worker-nice", "19"] + store_args, base)
    try:
        lat = []
        for i in range(n):
            t = time.perf_counter()
            st, _ = d.call("POST", "/v1/jobs", body(i))
            lat.append((time.perf_counter() - t) * 1e3)
            assert st == 202
        lat.sort()
        q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))]  # noqa: E731
        print(json.dumps({"store": what, "submits": n, "p50_ms": round(q(0.5), 3),
                          "p99_ms": round(q(0.99), 3), "max_ms": round(lat[-1], 3)}),
              flush=True)
    finally:
        d.stop()


try:
    one = throughput(1)
    two = throughput(2)
    # what two workers give in one daemon: the machine's own parallelism, for comparison
    both = throughput(1, 2)
    s1 = throughput(1, 1, sqlite=True)
    s2 = throughput(1, 2, sqlite=True)
    print(json.dumps({"speedup_two_daemons": round(two / one, 2),
                      "speedup_two_workers_one_daemon": round(both / one, 2),
                      "speedup_two_workers_sqlite": round(s2 / s1, 2)}), flush=True)
    latency(["--store", url], "postgresql")
    latency([], "sqlite")
    # the throwaway server runs with fsync=off: SQLite without a real fsync beside it
    shm = tempfile.mkdtemp(prefix="myoshared-pgbench-", dir="/dev/shm")
    try:
        latency([], "sqlite-tmpfs", base=shm)
    finally:
        shutil.rmtree(shm, ignore_errors=True)
finally:
    shutil.rmtree(tmp, ignore_errors=True)
