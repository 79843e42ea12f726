#!/usr/bin/python3
"""tests/bench/pg_queue.py — several daemons on one PostgreSQL queue (issue 21): throughput and
the cost of a submit.

usage: tests/pg/pg_cluster.sh run /usr/bin/python3 tests/bench/pg_queue.py MYOSHARED [JOBS]

On the throwaway server of tests/pg/pg_cluster.sh (MYO_TEST_PG_URL), it runs JOBS (default 60)
small solves (objective activation, 5 s, 100 intervals, distinct horizons) submitted up front,
and reports jobs per second from the first submit to the last job's end (its finished_at; the
client looks every 0.2 s, so its polling is not what is measured):
  - one daemon x 1 worker on the PostgreSQL store,
  - two daemons x 1 worker on the same database (submits alternating between them),
  - one daemon x 2 workers (the parallelism the machine gives two workers at all), and one
    daemon x 1 and x 2 workers on SQLite,
then the latency of 300 sequential submits (p50/p99, client side) to one daemon on
PostgreSQL (the throwaway server runs with fsync=off), on SQLite in a temporary directory (a
real fsync) and on SQLite in /dev/shm (none). Each daemon's worker runs at nice
19 during the latency runs. Prints one JSON line per measurement. Not part of any test suite:
it measures the machine it runs on.

Each throughput line also says what a job costs besides its solve, which a busy machine does not
change much (a ratio of two runs it does): cpu_ms_per_job of the daemons' own threads (HTTP,
JSON, the store's client; not the workers), of the workers (the solves), of the PostgreSQL
server (its backends and background processes) and of this client; and statements_per_job,
counted by the server (pg_stat_statements, which the script loads into the
throwaway server with a restart; statements are round trips, one each). MYO_BENCH_ONLY=pg runs
the three PostgreSQL throughput lines only; MYO_BENCH_VERBOSE=1 prints (to stderr) the
statements per job by kind and the sizes of the stored events after each of them.
"""
import calendar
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
ONLY = os.environ.get("MYO_BENCH_ONLY", "")
CLK = os.sysconf("SC_CLK_TCK")
PG_DATA = os.path.join(os.environ.get("PGHOST", ""), "data")


def cpu_s(pid, children=False):
    """CPU seconds of a process (all its threads), with its reaped children's when asked."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            st = f.read()
    except OSError:
        return 0.0
    f = st[st.rindex(")") + 2:].split()  # f[11], f[12]: utime, stime; f[13], f[14]: children's
    t = int(f[11]) + int(f[12]) + (int(f[13]) + int(f[14]) if children else 0)
    return t / CLK


def children_of(pid):
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    st = f.read()
                if int(st[st.rindex(")") + 2:].split()[1]) == pid:
                    out.append(int(d))
            except (OSError, ValueError, IndexError):
                pass
    return out


def server_cpu_s():
    """The PostgreSQL server's CPU seconds so far: the postmaster with its ended backends, and
    the processes it runs now."""
    with open(os.path.join(PG_DATA, "postmaster.pid")) as f:
        pm = int(f.readline())
    return cpu_s(pm, children=True) + sum(cpu_s(c) for c in children_of(pm))


def psql_out(sql):
    r = subprocess.run(["psql", "-X", "-q", "-A", "-t", "-d", url, "-c", sql],
                       check=True, capture_output=True, text=True)
    return r.stdout.strip()


def load_pg_stat_statements():
    """pg_stat_statements in the throwaway server (a restart); False when it cannot be."""
    ctl = os.environ.get("MYO_TEST_PG_CTL")
    try:
        if psql_out("SHOW shared_preload_libraries") != "pg_stat_statements":
            if ctl is None:
                return False
            psql_out("ALTER SYSTEM SET shared_preload_libraries = 'pg_stat_statements'")
            subprocess.run(ctl.split() + ["stop"], check=True, capture_output=True)
            subprocess.run(ctl.split() + ["start"], check=True, capture_output=True)
        psql_out("CREATE EXTENSION IF NOT EXISTS pg_stat_statements")
        return True
    except subprocess.CalledProcessError:
        return False


STATEMENTS = False  # set at the start: whether the server counts statements

# the statements of this script itself, not counted
MINE = "query NOT LIKE '%pg_stat%' AND query NOT LIKE 'DO $$%' AND query NOT LIKE 'SHOW%'"


def counters():
    """(statements,) the server ran so far"""
    if not STATEMENTS:
        return None
    return (int(psql_out(f"SELECT coalesce(sum(calls), 0) FROM pg_stat_statements WHERE {MINE}")),)


def statement_breakdown(n):
    """The statements of the last run, most frequent first, per job (MYO_BENCH_VERBOSE=1)."""
    rows = psql_out(f"SELECT calls, left(regexp_replace(query, '\\s+', ' ', 'g'), 110) FROM "
                    f"pg_stat_statements WHERE {MINE} ORDER BY calls DESC LIMIT 25")
    for line in rows.splitlines():
        calls, q = line.split("|", 1)
        print(f"  {int(calls) / n:7.2f}/job  {q}", file=sys.stderr)
    print("  events: type, count, mean bytes, mean bytes stored", file=sys.stderr)
    rows = psql_out("SELECT type, count(*), round(avg(length(json))), "
                    "round(avg(pg_column_size(json))) FROM events GROUP BY type ORDER BY type")
    for line in rows.splitlines():
        print("   ", line.replace("|", ", "), file=sys.stderr)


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


def wall_s(iso):
    """epoch seconds of an API time stamp (2026-12-25T11:40:00.123Z)"""
    return calendar.timegm(time.strptime(iso[:19], "%Y-%m-%dT%H:%M:%S")) + float(iso[19:-1] or 0)


def throughput(n_daemons, workers=1, sqlite=False):
    psql("TRUNCATE jobs CASCADE")
    store = [] if sqlite else ["--store", url]
    ds = [Daemon(f"t{n_daemons}-{workers}-{sqlite}-{k}", ["--workers", str(workers)] + store)
          for k in range(n_daemons)]
    cpu = {}
    try:
        time.sleep(0.3)  # the daemons' start (workers' hello, the schema) is not counted
        d0 = [cpu_s(d.proc.pid) for d in ds]
        w0 = [sum(cpu_s(c) for c in children_of(d.proc.pid)) for d in ds]
        p0 = server_cpu_s() if not sqlite else 0
        if STATEMENTS and not sqlite:
            psql_out("SELECT pg_stat_statements_reset()")
        c0 = counters() if not sqlite else None
        me0 = os.times()
        t0 = time.time()
        ids = []
        for i in range(jobs):
            st, b = ds[i % n_daemons].call("POST", "/v1/jobs", body(i))
            assert st == 202, (st, b)
            ids.append(json.loads(b)["id"])
        end = 0
        for j in ids:
            while True:
                st, b = ds[0].call("GET", f"/v1/jobs/{j}")
                v = json.loads(b)
                if v["status"] in ("succeeded", "failed", "cancelled"):
                    assert v["status"] == "succeeded"
                    end = max(end, wall_s(v["finished_at"]))
                    break
                time.sleep(0.2)
        dt = end - t0
        me1 = os.times()
        cpu["daemons"] = sum(cpu_s(d.proc.pid) for d in ds) - sum(d0)
        cpu["workers"] = sum(sum(cpu_s(c) for c in children_of(d.proc.pid)) for d in ds) - sum(w0)
        cpu["client"] = me1.user + me1.system - me0.user - me0.system
    finally:
        for d in ds:
            d.stop()
    line = {"store": "sqlite" if sqlite else "postgresql", "daemons": n_daemons,
            "workers_each": workers, "jobs": jobs, "seconds": round(dt, 2),
            "jobs_per_s": round(jobs / dt, 2)}
    if not sqlite:
        time.sleep(0.3)  # the daemons' backends end
        cpu["server"] = server_cpu_s() - p0
        c1 = counters()  # after the backends ended: their counts are all in
    line["cpu_ms_per_job"] = {k: round(v * 1e3 / jobs, 2) for k, v in cpu.items()}
    if not sqlite and c1 is not None:
        line["statements_per_job"] = round((c1[0] - c0[0]) / jobs, 2)
        if os.environ.get("MYO_BENCH_VERBOSE"):
            statement_breakdown(jobs)
    print(json.dumps(line), flush=True)
    return jobs / dt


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
    STATEMENTS = load_pg_stat_statements()
    one = throughput(1)
    two = throughput(2)
    # what two workers give in one daemon: the machine's own parallelism, for comparison
    both = throughput(1, 2)
    if ONLY == "pg":
        print(json.dumps({"speedup_two_daemons": round(two / one, 2),
                          "speedup_two_workers_one_daemon": round(both / one, 2)}), flush=True)
        sys.exit(0)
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
