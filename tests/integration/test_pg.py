#!/usr/bin/python3
"""tests/integration/test_pg.py — myoshared on the PostgreSQL job store (suite 'integration').

usage: tests/pg/pg_cluster.sh run test_pg.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

Each group runs on the throwaway server of tests/pg/pg_cluster.sh (MYO_TEST_PG_URL names its
database, MYO_TEST_PG_CTL stops and starts it); without it the group is skipped (77).

  daemon_kill  1 worker, 4 jobs; SIGKILL the daemon while the long one runs, restart it on the
               same --store once the lease ran out: every accepted job ends succeeded exactly
               once (one final event, one row), the one that was running ran twice (to the
               command line's result),
               finished ones are served unchanged
  shared       two daemons on one database, 1 worker each: an idempotent retry on the other
               daemon returns the same job, a job is followed and cancelled on the daemon that
               does not run it (its stream ends with the cancel); N jobs submitted alternately,
               one daemon SIGKILLed while both are busy and not restarted: every job succeeds
               exactly once (one final event, one row), with the results of a clean run
  shared_outage  the server stopped (longer than a lease) under two busy daemons: submits are
               503 on both; back, both go on without a restart and every accepted job
               succeeds once
  outage       the server stopped under a running daemon: a submit is 503 and nothing of it is
               stored, a finished job is still served; the server back: the same daemon takes
               jobs again without a restart. The password in --store never reaches the log.
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (LONG, SLOW, SMALL, Daemon, cli_result, close, main,  # noqa: E402
                         mkdtemp, strip_wall_time)

FINAL = ("result", "failed", "cancelled")
URL = os.environ.get("MYO_TEST_PG_URL")
CTL = os.environ.get("MYO_TEST_PG_CTL")
LEASE_S = 3
# the shared group: N jobs of DISTINCT requests (the 100 in the plain build)
N = 100 if SLOW == 1 else 24
DISTINCT = 20


def request(i):
    """Small distinct jobs of about half a second (as in test_durability.py): long enough for
    the kill to find one running."""
    return {"preset": "elbow-flexors", "objective": {"kind": "fatigue"},
            "horizon_s": 6 + 0.25 * i,
            "discretization": {"intervals": 300 if SLOW == 1 else 100}}


def psql(sql):
    out = subprocess.run(["psql", "-X", "-q", "-At", "-v", "ON_ERROR_STOP=1", "-d", URL, "-c",
                          sql], check=True, capture_output=True, text=True).stdout
    return [line.split("|") for line in out.splitlines()]


def store_rows():
    """(job rows, {job id: final events}) read straight from the database."""
    rows = int(psql("SELECT count(*) FROM jobs")[0][0])
    finals = {j: int(n) for j, n in psql(
        "SELECT job_id, count(*) FROM events WHERE type IN ('result','failed','cancelled') "
        "GROUP BY job_id")}
    return rows, finals


def events(d, jid):
    return d.ndjson(f"/v1/jobs/{jid}/events")[2]


def ctl(what):
    subprocess.run(f"{CTL} {what}", shell=True, check=True)


# ------------------------------------------------------------------ daemon_kill
def group_daemon_kill(c, exe, cli, root, s):
    # several daemons may share the database: a job is taken from a dead one when its lease
    # runs out, so the restart waits that long (the lease's minimum, 3 s) for it to have
    args = ["--workers", "1", "--store", URL, "--lease-s", str(LEASE_S)]
    d = Daemon(exe, args)
    try:
        c.ok(d.wait_ready(), "ready")
        opened = [l for l in d.log_lines() if l.get("msg") == "job store open"]
        c.ok(opened and opened[0]["path"].startswith("postgresql://postgres@"),
             f"the log names the database: {opened and opened[0]}")
        # the second one runs for seconds: the kill lands while it runs, whatever the load
        jobs = [request(0), LONG, request(2), request(3)]
        ids = [d.submit(job) for job in jobs]

        def state():
            docs = {j: d.job(j) for j in ids}
            return ([j for j in ids if docs[j]["status"] == "succeeded"],
                    docs[ids[1]]["status"] == "running" and docs[ids[1]]["iterations"] > 0)

        # the first finished, the long one running, when the daemon dies
        deadline = time.monotonic() + 120 * SLOW
        done = []
        while time.monotonic() < deadline:
            done, running = state()
            if done and running:
                break
            time.sleep(0.01)
        before = {j: (d.job(j), events(d, j)) for j in done}
        d.signal(signal.SIGKILL)
        c.eq(d.wait_exit(10), -signal.SIGKILL, "the daemon is dead")
    finally:
        d.kill()
        d.log.close()
    in_store = dict(psql("SELECT id, status FROM jobs"))
    was_running = [j for j in ids if in_store.get(j) == "running"]
    c.ok(done == ids[:1] and was_running == ids[1:2],
         f"the long job running at the kill, the first finished: {sorted(in_store.values())}")
    time.sleep(LEASE_S + 1)  # its last renewal was at most a second before the kill

    d = Daemon(exe, args)
    try:
        c.ok(d.wait_ready(), "restarted: ready")
        opened = [l for l in d.log_lines() if l.get("msg") == "job store open"]
        c.ok(opened and opened[0]["requeued"] == 1 and opened[0]["failed"] == 0,
             f"restart log: {opened and opened[0]}")
        for j, (doc, ev) in before.items():
            c.ok(d.job(j) == doc, f"finished job {j} served unchanged after the restart")
            c.ok(events(d, j) == ev, f"event log of {j} replayed unchanged after the restart")
        docs = {}
        for j in ids:
            docs[j] = d.wait_final(j, 120)
        c.ok(all(docs[j] and docs[j]["status"] == "succeeded" for j in ids),
             f"every accepted job succeeded: {[docs[j] and docs[j]['status'] for j in ids]}")
        for i, j in enumerate(ids):
            ev = events(d, j)
            c.eq(sum(e["type"] in FINAL for e in ev), 1, f"job {i}: one final event")
            c.ok(ev and ev[-1]["type"] == "result", f"job {i}: ends with its result")
            c.ok(docs[j] and docs[j]["result"]["verification"]["passed"] is True,
                 f"job {i}: verification passed")
        for j in was_running:
            c.eq(docs[j] and docs[j]["attempts"], 2, "the job that was running ran again")
            # its second run is the solve a clean one gives, to the last bit
            want = strip_wall_time(cli_result(cli, jobs[ids.index(j)], mkdtemp("myo-pg-")))
            diff = docs[j] and close(strip_wall_time(docs[j]["result"]), want)
            c.ok(diff is None, f"the re-run's result equals the command line's (differs at {diff})")
            c.ok(events(d, j)[-1]["seq"] > 1024, "its events go on above the reservation")
        starts = [l["job"] for l in d.log_lines() if l.get("msg") == "job started"]
        c.eq(len(starts), len(set(starts)), "no job started twice after the restart")
        c.ok(not set(starts) & set(done), "no finished job ran again")
        rows, finals = store_rows()
        c.eq(rows, len(ids), "one row per accepted job in the store")
        c.ok(all(finals.get(j) == 1 for j in ids), f"one final event per job stored: {finals}")
    finally:
        c.eq(d.stop(), 0, "exit status after the restart")
        d.check_logs(c)


# ------------------------------------------------------------------ outage
def group_outage(c, exe, cli, root, s):
    # trust authentication: the password is carried, not checked; it must never be shown
    secret = "Pa55-not-for-logs"
    url = URL.replace("postgresql://", f"postgresql://postgres:{secret}@", 1)
    d = Daemon(exe, ["--workers", "1", "--store", url])
    try:
        c.ok(d.wait_ready(), "ready")
        first = d.submit(SMALL)
        c.eq(d.wait_final(first)["status"], "succeeded", "a job before the outage")
        ctl("stop")
        r = d.post("/v1/jobs", SMALL)
        c.eq(r.status, 503, f"submit while the server is down: {r.status} {r.body[:200]!r}")
        r = d.post("/v1/jobs", SMALL)
        c.eq(r.status, 503, "and again")
        c.eq(d.get(f"/v1/jobs/{first}").status, 200, "a finished job is still served")
        ctl("start")
        second = d.submit(SMALL)  # the first call after the restart reconnects
        c.eq(d.wait_final(second)["status"], "succeeded", "a job after the outage")
        rows = sorted(r[0] for r in psql("SELECT id FROM jobs"))
        c.eq(rows, sorted([first, second]), "only the accepted jobs are stored")
        c.ok(d.metrics().get("myoshare_store_errors_total", 0) >= 2,
             "the store's failures are counted")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)  # JSON lines only: no notice of libpq's on stderr
    text = d.log_text()
    c.ok(secret not in text, "the password is not in the log")
    c.ok("cannot accept a job" in text, "the refused submits are logged")


# ------------------------------------------------------------------ shared
def runner_of(daemons, jid, timeout=60):
    """The daemon whose log says it started jid (the last to start it), or None."""
    deadline = time.monotonic() + timeout * SLOW
    while time.monotonic() < deadline:
        for d in daemons:
            if any(l.get("msg") == "job started" and l.get("job") == jid for l in d.log_lines()):
                return d
        time.sleep(0.02)
    return None


def group_shared(c, exe, cli, root, s):
    # the results a clean run gives: one daemon on its own SQLite store
    clean = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(clean.wait_ready(), "clean run: ready")
        ids = [clean.submit(request(i)) for i in range(DISTINCT)]
        docs = {j: clean.wait_final(j, 300) for j in ids}
        want = [strip_wall_time(docs[j]["result"]) if docs[j] and "result" in docs[j] else None
                for j in ids]
        c.ok(all(w is not None for w in want), "clean run: every job has a result")
    finally:
        c.eq(clean.stop(), 0, "clean run: exit status")

    # --queue-size bounds the queue of all daemons together
    args = ["--workers", "1", "--store", URL, "--lease-s", str(LEASE_S), "--queue-size", "1000"]
    a, b = Daemon(exe, args, name="a"), Daemon(exe, args, name="b")
    try:
        c.ok(a.wait_ready() and b.wait_ready(), "two daemons on one database: ready")
        names = [[l.get("daemon") for l in d.log_lines() if l.get("msg") == "job store open"]
                 for d in (a, b)]
        c.ok(names[0] and names[1] and names[0][0] != names[1][0],
             f"each daemon has its own id in the log: {names}")

        # an idempotent retry on b of a submit made on a: the same job
        key = {"Idempotency-Key": "shared-retry-1"}
        r1 = a.post("/v1/jobs", SMALL, key)
        r2 = b.post("/v1/jobs", SMALL, key)
        c.eq((r1.status, r2.status), (202, 200), "submit on a, retry on b")
        c.eq(r2.header("Location"), r1.header("Location"), "the retry names the same job")
        c.eq(b.post("/v1/jobs", LONG, key).status, 422, "the key with another body on b")
        jid = r1.json()["id"]
        doc = b.wait_final(jid)
        c.eq(doc and doc["status"], "succeeded", "b follows a's job to its end")
        ev = events(b, jid)
        c.ok(ev and ev[0]["type"] == "queued" and ev[-1]["type"] == "result" and
             sum(e["type"] in FINAL for e in ev) == 1, "b streams a's job: queued ... result")

        # a cancel across daemons: on the one that does not run the job
        long_id = a.submit(LONG)
        runner = runner_of((a, b), long_id)
        other = b if runner is a else a
        c.ok(runner is not None, "the long job started on one of them")
        doc = other.wait_status(long_id, ("running",), 60)
        c.eq(doc and doc["status"], "running", "the other daemon sees it running")
        c.ok(doc and doc["attempts"] == 1, "with its attempt counted")
        follow = []

        def stream_other():
            conn, resp = other.stream(f"/v1/jobs/{long_id}/events")
            try:
                for line in resp:
                    if line.strip():
                        e = json.loads(line)
                        if e.get("type") != "heartbeat":
                            follow.append(e)
            finally:
                conn.close()

        t = threading.Thread(target=stream_other)
        t.start()
        # the runner writes its progress to the store every second: the other daemon shows it,
        # and its stream delivers iteration events while the job runs
        doc = other.wait_for(lambda: (other.job(long_id) or {}).get("iterations", 0) > 0, 60)
        c.ok(doc, "the other daemon shows the job's progress while it runs")
        live = other.wait_for(lambda: any(e["type"] == "iteration" for e in follow), 60)
        c.ok(live, "the stream on the other daemon gets iteration events while the job runs")
        r = other.request("DELETE", f"/v1/jobs/{long_id}")
        c.eq(r.status, 202, f"DELETE on the other daemon: {r.status} {r.body[:200]!r}")
        doc = other.wait_final(long_id, 60)
        c.eq(doc and doc["status"], "cancelled", "cancelled through the store")
        t.join(120 * SLOW)
        ev = list(follow)
        seqs = [e["seq"] for e in ev]
        c.ok(ev and ev[0]["type"] == "queued" and ev[-1]["type"] == "cancelled" and
             all(x < y for x, y in zip(seqs, seqs[1:])),
             f"a stream on the other daemon ends with the cancel: {[e['type'] for e in ev][-3:]}")
        c.eq(sum(e["type"] in FINAL for e in ev), 1, "one final event in that stream")
        # resumed after its first iteration event, on the daemon that ran the job
        first = next((e["seq"] for e in ev if e["type"] == "iteration"), 0)
        rest = runner.ndjson(f"/v1/jobs/{long_id}/events", {"Last-Event-ID": str(first)})[2]
        rs = [e["seq"] for e in rest]
        c.ok(rest and rs[0] > first and all(x < y for x, y in zip(rs, rs[1:])) and
             rest[-1]["type"] == "cancelled",
             f"resumed with Last-Event-ID on the runner: {[e['type'] for e in rest][-2:]}")

        # N jobs submitted alternately; b dies while both are busy and is not restarted
        ids = [(a if i % 2 == 0 else b).submit(request(i % DISTINCT)) for i in range(N)]

        def started(d):
            return [l["job"] for l in d.log_lines() if l.get("msg") == "job started"]

        def busy(d):
            """(jobs of ids started and not finished, jobs finished): one read of the log"""
            lines = d.log_lines()
            s = [l["job"] for l in lines if l.get("msg") == "job started"]
            f = [l["job"] for l in lines if l.get("msg") == "job finished"]
            return [j for j in s if j in ids and j not in f], f

        deadline = time.monotonic() + 300 * SLOW
        while time.monotonic() < deadline:
            busy_b, finished_b = busy(b)
            if len(finished_b) >= 3 and busy(a)[0] and busy_b:
                break
            time.sleep(0.01)
        b.signal(signal.SIGKILL)
        c.eq(b.wait_exit(10), -signal.SIGKILL, "b is dead")
        # what b ran when it died, from its whole log: a job it logs as finished has not
        # necessarily reached the store (the write comes after the line), one it does not has
        # not (it may have finished since the look above, before the kill)
        victims = busy(b)[0]
        victim = victims[-1] if victims else None
        c.ok(victim is not None, "b was running a job when it died")
        docs = {}
        for j in ids:
            docs[j] = a.wait_final(j, 600)
        ok = [j for j in ids if docs[j] and docs[j]["status"] == "succeeded"]
        c.eq(len(ok), N, f"every one of the {N} jobs succeeded")
        for i, j in enumerate(ids):
            doc = docs[j]
            if not doc or "result" not in doc:
                continue
            diff = close(strip_wall_time(doc["result"]), want[i % DISTINCT])
            c.ok(diff is None, f"job {i}: the result of a clean run (differs at {diff})")
        for i, j in enumerate(ids[:: max(1, N // 10)]):
            ev = events(a, j)
            seqs = [e["seq"] for e in ev]
            c.ok(ev and ev[0]["type"] == "queued" and ev[-1]["type"] == "result" and
                 all(x < y for x, y in zip(seqs, seqs[1:])), f"job {j}: its events in order")
        if victim is not None:
            c.eq(docs[victim] and docs[victim]["attempts"], 2, "b's running job ran again on a")
        lines = [l for l in a.log_lines() if l.get("msg", "").startswith("leases expired")]
        c.ok(lines and sum(l["requeued"] for l in lines) >= 1,
             f"a put b's job back in the queue when its lease ran out: {lines}")
        # b's running job ran twice; so may one whose end b logged but had not written yet
        again = [j for j in ids if docs[j] and docs[j]["attempts"] == 2]
        c.ok(victim in again and len(again) <= 2 and all(j in started(b) for j in again),
             f"b's jobs alone ran again, its running one among them: {len(again)}")
        runs = started(a) + started(b)
        c.eq(len([j for j in runs if j in ids]), N + len(again),
             "each job started once, but those twice")
        rows, finals = store_rows()
        c.eq(rows, N + 2, "one row per accepted job in the store")
        c.ok(all(n == 1 for n in finals.values()) and len(finals) == N + 2,
             f"one final event per job in the store ({len(finals)} jobs)")
    finally:
        b.kill()
        b.log.close()
        c.eq(a.stop(), 0, "exit status of a")
        a.check_logs(c)


# ------------------------------------------------------------------ shared_outage
def group_shared_outage(c, exe, cli, root, s):
    args = ["--workers", "1", "--store", URL, "--lease-s", str(LEASE_S)]
    a, b = Daemon(exe, args, name="a"), Daemon(exe, args, name="b")
    try:
        c.ok(a.wait_ready() and b.wait_ready(), "two daemons: ready")
        ids = [(a if i % 2 == 0 else b).submit(request(i)) for i in range(6)]

        def started(d):
            return [l["job"] for l in d.log_lines() if l.get("msg") == "job started"]

        ok = a.wait_for(lambda: started(a) and started(b), 120)
        c.ok(ok, "both daemons run a job")
        ctl("stop")
        for d in (a, b):
            r = d.post("/v1/jobs", SMALL)
            c.eq(r.status, 503, f"submit to {d} while the server is down: {r.status}")
        # longer than a lease: when the server is back a daemon may find the other's lease
        # run out before that one renews it; either way every job ends once
        time.sleep(LEASE_S + 1)
        ctl("start")
        late = b.submit(SMALL)  # the first call after the restart reconnects
        ids.append(late)
        docs = {j: a.wait_final(j, 300) for j in ids}
        c.ok(all(docs[j] and docs[j]["status"] == "succeeded" for j in ids),
             f"every accepted job succeeded: {[docs[j] and docs[j]['status'] for j in ids]}")
        # a result that finished during the outage waits in memory; the daemon writes it
        # once its leases are renewed again (within a second of the server's return)
        a.wait_for(lambda: len(store_rows()[1]) == len(ids), 60)
        rows, finals = store_rows()
        c.eq(rows, len(ids), "only the accepted jobs are stored")
        c.ok(all(finals.get(j) == 1 for j in ids), f"one final event per job: {finals}")
        c.ok(a.proc.poll() is None and b.proc.poll() is None, "both daemons lived through it")
    finally:
        c.eq(b.stop(), 0, "exit status of b")
        c.eq(a.stop(), 0, "exit status of a")
        a.check_logs(c)
        b.check_logs(c)
    for d in (a, b):
        renewals = [l for l in d.log_lines() if "cannot renew the leases" in l.get("msg", "")]
        c.ok(len(renewals) <= 1, f"the outage is logged once, not every second: {len(renewals)}")


GROUPS = {"daemon_kill": group_daemon_kill, "outage": group_outage,
          "shared": group_shared, "shared_outage": group_shared_outage}

if __name__ == "__main__":
    if URL is None or CTL is None:
        print("no PostgreSQL server: run through tests/pg/pg_cluster.sh", file=sys.stderr)
        sys.exit(77)
    sys.exit(main(GROUPS, sys.argv))
