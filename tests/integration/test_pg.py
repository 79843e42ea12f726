#!/usr/bin/python3
"""tests/integration/test_pg.py — myoshared on the PostgreSQL job store (suite 'integration').

usage: tests/pg/pg_cluster.sh run test_pg.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

Each group runs on the throwaway server of tests/pg/pg_cluster.sh (MYO_TEST_PG_URL names its
database, MYO_TEST_PG_CTL stops and starts it); without it the group is skipped (77).

  daemon_kill  1 worker, 4 jobs; SIGKILL the daemon while the long one runs, restart it on the
               same --store: every accepted job ends succeeded exactly once (one final event,
               one row), the one that was running ran twice (to the command line's result),
               finished ones are served unchanged
  outage       the server stopped under a running daemon: a submit is 503 and nothing of it is
               stored, a finished job is still served; the server back: the same daemon takes
               jobs again without a restart. The password in --store never reaches the log.
"""
import os
import signal
import subprocess
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (LONG, SLOW, SMALL, Daemon, cli_result, close, main,  # noqa: E402
                         mkdtemp, strip_wall_time)

FINAL = ("result", "failed", "cancelled")
URL = os.environ.get("MYO_TEST_PG_URL")
CTL = os.environ.get("MYO_TEST_PG_CTL")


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
    args = ["--workers", "1", "--store", URL]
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


GROUPS = {"daemon_kill": group_daemon_kill, "outage": group_outage}

if __name__ == "__main__":
    if URL is None or CTL is None:
        print("no PostgreSQL server: run through tests/pg/pg_cluster.sh", file=sys.stderr)
        sys.exit(77)
    sys.exit(main(GROUPS, sys.argv))
