#!/usr/bin/python3
"""tests/integration/test_durability.py — the job store of myoshared (suite 'integration').

usage: test_durability.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

  daemon_kill  2 workers, 20 queued jobs; SIGKILL the daemon while jobs run, restart it on the
               same --data-dir: every accepted job ends succeeded exactly once (one final
               event, one row), results equal a clean run, finished jobs and their event logs
               are served unchanged after the restart
  worker_kill  the same with SIGKILL of workers: killed runs are queued again; with
               --max-attempts 1 the job fails with reason attempts_exhausted
  store_faults read-only, full and unknown-version data directories, and a data directory
               in use by another daemon, at start: exit 1 and a clear message; a full disk while running: 503 for a submit, a finished result
               kept in memory and written once there is room again (tmpfs: needs root)
  idempotency  Idempotency-Key: same key and body -> the same job (200), another body -> 422,
               bad keys -> 400, concurrent duplicates -> one job; still so after a restart
  retention    --retain-jobs and --retain-days delete the oldest finished jobs (at start and
               periodically); --max-jobs only limits the memory cache: older jobs are read
               back from the store
"""
import json
import os
import resource
import signal
import sqlite3
import subprocess
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (SLOW, SMALL, Daemon, cli_result, close, main, mkdtemp,  # noqa: E402
                         parallel, strip_wall_time)

FINAL = ("result", "failed", "cancelled")


def request(i):
    """Twenty small, distinct jobs of about half a second each (0.56-0.64 s measured with the
    frontal factorization; on 100 intervals they took 0.2 s, too short for a kill to land).
    Under ASan (SLOW > 1) 100 intervals take about what 300 take in the plain build, and the
    group runs 40 of them and more."""
    return {"preset": "elbow-flexors", "objective": {"kind": "fatigue"},
            "horizon_s": 6 + 0.25 * i,
            "discretization": {"intervals": 300 if SLOW == 1 else 100}}


def events(d, jid):
    return d.ndjson(f"/v1/jobs/{jid}/events")[2]


def wait_all_final(d, ids, timeout=300):
    deadline = time.monotonic() + timeout * SLOW
    docs = {}
    for jid in ids:
        left = max(1.0, deadline - time.monotonic()) / SLOW
        docs[jid] = d.wait_final(jid, left)
    return docs


def store_rows(data_dir):
    """(job rows, {job id: number of final events}) read straight from the database."""
    db = sqlite3.connect(f"file:{data_dir}/myoshare.db?mode=ro", uri=True)
    try:
        rows = db.execute("SELECT count(*) FROM jobs").fetchone()[0]
        finals = dict(db.execute(
            "SELECT job_id, count(*) FROM events WHERE type IN ('result','failed','cancelled') "
            "GROUP BY job_id").fetchall())
        return rows, finals
    finally:
        db.close()


def check_once(c, d, data_dir, ids, docs, want, what):
    """Every job succeeded, once, with the wanted result."""
    ok = [j for j in ids if docs[j] and docs[j]["status"] == "succeeded"]
    c.eq(len(ok), len(ids), f"{what}: every accepted job succeeded")
    for i, jid in enumerate(ids):
        doc = docs[jid]
        if not doc or "result" not in doc:
            continue
        diff = close(strip_wall_time(doc["result"]), want[i])
        c.ok(diff is None, f"{what}: job {i} result differs from the clean run at {diff}")
        ev = events(d, jid)
        finals = [e for e in ev if e["type"] in FINAL]
        c.eq(len(finals), 1, f"{what}: job {i} has one final event")
        c.ok(ev and ev[-1]["type"] == "result", f"{what}: job {i} ends with its result event")
        c.eq(ev and ev[0]["type"], "queued", f"{what}: job {i} starts with queued")
        seqs = [e["seq"] for e in ev]
        c.ok(all(a < b for a, b in zip(seqs, seqs[1:])), f"{what}: job {i} seq increasing")
    rows, finals = store_rows(data_dir)
    c.eq(rows, len(ids), f"{what}: one row per accepted job in the store (no duplicate)")
    c.ok(all(finals.get(j) == 1 for j in ids), f"{what}: one final event per job in the store")


def clean_results(c, exe):
    d = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(d.wait_ready(), "clean run: ready")
        ids = [d.submit(request(i)) for i in range(20)]
        docs = wait_all_final(d, ids)
        return [strip_wall_time(docs[j]["result"]) if docs[j] and "result" in docs[j] else None
                for j in ids]
    finally:
        c.eq(d.stop(), 0, "clean run: exit status")


# ------------------------------------------------------------------ daemon_kill
def group_daemon_kill(c, exe, cli, root, s):
    want = clean_results(c, exe)
    data = os.path.join(mkdtemp("myoshared-durable-"), "data")
    d = Daemon(exe, ["--workers", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready")
        ids = [d.submit(request(i)) for i in range(20)]

        def state():
            docs = {j: d.job(j) for j in ids}
            return ([j for j in ids if docs[j]["status"] == "succeeded"],
                    [j for j in ids if docs[j]["status"] == "running" and
                     docs[j]["iterations"] > 0])

        # let a few finish; what they serve now must be served the same after the restart
        deadline = time.monotonic() + 120 * SLOW
        while time.monotonic() < deadline and len(state()[0]) < 3:
            time.sleep(0.05)
        before = {j: (d.job(j), events(d, j)) for j in state()[0]}
        # and kill while two are running
        while time.monotonic() < deadline:
            done, running = state()
            if len(running) == 2:
                break
            time.sleep(0.01)
        d.signal(signal.SIGKILL)
        c.eq(d.wait_exit(10), -signal.SIGKILL, "the daemon is dead")
    finally:
        d.kill()
        d.log.close()
    db = sqlite3.connect(f"file:{data}/myoshare.db?mode=ro", uri=True)
    counts = dict(db.execute("SELECT status, count(*) FROM jobs GROUP BY status").fetchall())
    running = [r[0] for r in db.execute("SELECT id FROM jobs WHERE status='running'")]
    done = [r[0] for r in db.execute("SELECT id FROM jobs WHERE status='succeeded'")]
    db.close()
    c.ok(len(before) >= 3, f"{len(before)} jobs finished before the kill")
    # the daemon said two were running just before the kill; on a loaded machine one of them
    # can finish (or the next not be stored as started yet) before the signal lands: what
    # counts below is what the store says was running
    c.ok(len(running) >= 1, f"jobs running at the kill ({counts})")
    # the workers die with their daemon (PR_SET_PDEATHSIG): nothing runs on the old data
    d = Daemon(exe, ["--workers", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "restarted: ready")
        opened = [l for l in d.log_lines() if l.get("msg") == "job store open"]
        c.ok(opened and opened[0]["requeued"] == len(running) and
             opened[0]["queued"] == counts.get("queued", 0) and opened[0]["failed"] == 0,
             f"restart log: {opened and opened[0]}, store before: {counts}")
        # the finished ones are there at once, unchanged, with their event logs
        for j, (doc, ev) in before.items():
            now = d.job(j)
            c.ok(now == doc, f"finished job {j} served unchanged after the restart: "
                 f"{[k for k in doc if now.get(k) != doc[k]]}")
            c.ok(events(d, j) == ev, f"event log of {j} replayed unchanged after the restart")
            st, _, sse_ev, _ = d.sse(f"/v1/jobs/{j}/events")
            c.ok([e[2] for e in sse_ev] == ev, f"SSE replay of {j} after the restart")
        docs = wait_all_final(d, ids)
        check_once(c, d, data, ids, docs, want, "daemon SIGKILL")
        again = [j for j in running if docs[j]]
        c.ok(all(docs[j]["attempts"] == 2 for j in again),
             f"the jobs that were running ran again: {[docs[j]['attempts'] for j in again]}")
        # events of a re-run job: numbers go on above any handed out before the crash
        for j in again:
            ev = events(d, j)
            c.eq(sum(e["type"] == "started" for e in ev), 2, f"{j}: two started events")
            c.ok(ev[-1]["seq"] > 1024, f"{j}: events after the restart above the reservation")
        starts = [l["job"] for l in d.log_lines() if l.get("msg") == "job started"]
        c.eq(len(starts), len(set(starts)), "no job started twice after the restart")
        c.ok(not set(starts) & set(done), "no finished job ran again")
        c.eq(d.metrics().get("myoshare_jobs_requeued_total"), float(len(running)),
             "re-queues counted")
    finally:
        c.eq(d.stop(), 0, "exit status after the restart")
        d.check_logs(c)


# ------------------------------------------------------------------ worker_kill
def group_worker_kill(c, exe, cli, root, s):
    tmp = mkdtemp("myoshared-durable-")
    d = Daemon(exe, ["--workers", "2"])
    killed = []
    try:
        c.ok(d.wait_ready(), "ready")
        ids = [d.submit(request(i)) for i in range(20)]
        # SIGKILL the worker of three running jobs, one after the other
        for _ in range(3):
            deadline = time.monotonic() + 60 * SLOW
            target = None
            while time.monotonic() < deadline and target is None:
                for j in ids:
                    doc = d.job(j)
                    if j not in killed and doc["status"] == "running" and doc["iterations"] > 2:
                        target = j
                        break
                time.sleep(0.02)
            if not c.ok(target is not None, "a running job to kill"):
                break
            pids = [l["worker_pid"] for l in d.log_lines()
                    if l.get("msg") == "job started" and l.get("job") == target]
            os.kill(pids[-1], signal.SIGKILL)
            killed.append(target)
        docs = wait_all_final(d, ids)
        ok = [j for j in ids if docs[j] and docs[j]["status"] == "succeeded"]
        c.eq(len(ok), 20, "every job succeeded after the worker kills")
        # (a kill can miss its job when it ends just then: count the re-runs themselves)
        rerun = [j for j in ids if docs[j] and docs[j]["attempts"] > 1]
        c.eq(len(rerun), 3, "three jobs ran twice")
        for j in rerun:
            i = ids.index(j)
            c.eq(docs[j]["attempts"], 2, f"killed job {i}: two attempts")
            diff = close(strip_wall_time(docs[j]["result"]),
                         strip_wall_time(cli_result(cli, request(i), tmp)))
            c.ok(diff is None, f"killed job {i}: result equals `myoshare solve` ({diff})")
        for j in ids:
            ev = events(d, j)
            c.eq(sum(e["type"] in FINAL for e in ev), 1, f"job {j}: one final event")
        rows, finals = store_rows(d.data_dir)
        c.eq(rows, 20, "20 rows in the store")
        c.ok(all(finals.get(j) == 1 for j in ids), "one final event per job in the store")
        m = d.metrics()
        c.eq(m.get("myoshare_jobs_requeued_total"), 3.0, "three re-queues")
        c.eq(m.get('myoshare_worker_restarts_total{reason="crash"}'), 3.0, "three crashes")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # bounded: with --max-attempts 1 the first crash fails the job
    d = Daemon(exe, ["--workers", "1", "--max-attempts", "1"])
    try:
        c.ok(d.wait_ready(), "ready (max-attempts 1)")
        jid = d.submit(request(19))
        pid = d.worker_pid(jid)
        d.wait_status(jid, ("running",))
        time.sleep(0.2)
        os.kill(pid, signal.SIGKILL)
        doc = d.wait_final(jid, 30)
        c.eq(doc["status"], "failed", "attempts exhausted: failed")
        c.eq(doc["error"]["reason"], "attempts_exhausted", "reason attempts_exhausted")
        c.ok("signal 9" in doc["error"]["message"], f"message names the signal: {doc['error']}")
        c.ok(not s.errors(doc, "service.schema.json", "job"), "failed job schema")
        c.eq(d.metrics().get('myoshare_jobs_failed_total{reason="attempts_exhausted"}'), 1.0,
             "counted by reason")
        nxt = d.submit(SMALL)
        c.eq(d.wait_final(nxt)["status"], "succeeded", "the next job succeeds")
    finally:
        c.eq(d.stop(), 0, "exit status (max-attempts 1)")
        d.check_logs(c)


# ------------------------------------------------------------------ store_faults
def start_fails(c, exe, data, what, needle, preexec_fn=None):
    tmp = mkdtemp("myoshared-fault-")
    port_file = os.path.join(tmp, "port")
    try:
        p = subprocess.run([exe, "--listen", "127.0.0.1:0", "--port-file", port_file,
                            "--data-dir", data, "--workers", "1"], capture_output=True,
                           timeout=30 * SLOW, preexec_fn=preexec_fn)
    except subprocess.TimeoutExpired:
        c.ok(False, f"{what}: the daemon did not exit")
        return
    err = p.stderr.decode("utf-8", "replace")
    c.eq(p.returncode, 1, f"{what}: exit status")
    c.ok(needle in err and data in err, f"{what}: the message says {needle!r} and the path: {err}")
    c.ok(not os.path.exists(port_file), f"{what}: never listened")


def mount_tmpfs(path, opts):
    os.makedirs(path, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", path],
                          capture_output=True).returncode == 0


def umount(path):
    subprocess.run(["umount", "-l", path], capture_output=True)


def fill(path):
    """Writes a file until the file system is full."""
    with open(os.path.join(path, "filler"), "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    try:  # the last partial block too
        with open(os.path.join(path, "filler2"), "wb") as f:
            while True:
                f.write(b"\0" * 512)
                f.flush()
    except OSError:
        pass


def group_store_faults(c, exe, cli, root, s):
    tmp = mkdtemp("myoshared-fault-")
    root_user = os.geteuid() == 0
    # a data directory that is not a directory, and an unknown schema version
    bad = os.path.join(tmp, "file")
    open(bad, "w").close()
    start_fails(c, exe, bad, "data dir is a file", "not a directory")
    newer = os.path.join(tmp, "newer")
    os.makedirs(newer)
    db = sqlite3.connect(os.path.join(newer, "myoshare.db"))
    db.execute("PRAGMA user_version=99")
    db.close()
    start_fails(c, exe, newer, "unknown schema version", "schema version 99")
    # one daemon per data directory
    d = Daemon(exe, ["--workers", "1"])
    try:
        start_fails(c, exe, d.data_dir, "a second daemon on the same store", "another myoshared")
        c.eq(d.get("/livez").status, 200, "the first daemon is unharmed")
    finally:
        c.eq(d.stop(), 0, "exit status of the first daemon")

    # read-only: a fresh directory, and an existing store on a read-only file system
    ro = os.path.join(tmp, "ro")
    if root_user:
        c.ok(mount_tmpfs(ro, "size=4m"), "mount a tmpfs")
        try:
            d = Daemon(exe, ["--workers", "1"], data_dir=ro)
            c.ok(d.wait_ready(), "a store on the tmpfs")
            jid = d.submit(SMALL)
            c.eq(d.wait_final(jid)["status"], "succeeded", "a job in it")
            c.eq(d.stop(), 0, "stopped")
            subprocess.run(["mount", "-o", "remount,ro", ro], check=True)
            start_fails(c, exe, ro, "read-only file system", "Read-only")
            sub = os.path.join(ro, "new")
            start_fails(c, exe, sub, "read-only file system, new directory", "Read-only")
        finally:
            umount(ro)
    else:
        os.makedirs(ro)
        os.chmod(ro, 0o500)
        start_fails(c, exe, ro, "read-only directory", "cannot write")

    # full at start: a tmpfs filled to the last block (root), else a file-size limit
    full = os.path.join(tmp, "full")
    if root_user:
        c.ok(mount_tmpfs(full, "size=256k"), "mount a small tmpfs")
        try:
            fill(full)
            start_fails(c, exe, full, "full file system", "full")
        finally:
            umount(full)
    else:
        def small_files():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))
        os.makedirs(full)
        start_fails(c, exe, full, "file size limit", "cannot", preexec_fn=small_files)

    if not root_user:
        print("SKIP: a full disk while running needs root (tmpfs)", flush=True)
        return
    # full while running: the submit is 503 (nothing accepted), a result waits in memory
    run = os.path.join(tmp, "run")
    c.ok(mount_tmpfs(run, "size=2m"), "mount a tmpfs for the running daemon")
    d = None
    try:
        d = Daemon(exe, ["--workers", "1"], data_dir=run)
        c.ok(d.wait_ready(), "ready on the tmpfs")
        first = d.submit(SMALL)
        c.eq(d.wait_final(first)["status"], "succeeded", "a job before the disk fills")
        # about 1.5 s (1000 intervals; under ASan 300), with a result small enough for the
        # 2 MB tmpfs, and no time limit that a loaded machine could reach (under ASan the
        # default 60 s was)
        long_job = dict(request(10), discretization={"intervals": 1000 if SLOW == 1 else 300},
                        output={"sample_interval_s": 0.1}, solver={"time_limit_s": 600})
        jid = d.submit(long_job)
        d.wait_status(jid, ("running",))
        fill(run)
        r = d.post("/v1/jobs", SMALL)
        c.eq(r.status, 503, "submit on a full disk: 503")
        c.eq(r.header("Content-Type"), "application/problem+json", "503 is a problem document")
        c.ok("store" in r.json().get("detail", ""), f"503 says why: {r.body[:200]!r}")
        c.ok(r.header("Retry-After") is not None, "503 has Retry-After")
        doc = d.wait_final(jid, 60)
        c.eq(doc["status"], "succeeded", "the running job finished (result kept in memory)")
        c.eq(d.wait_metric("myoshare_store_unsaved_jobs", 1.0), 1.0, "one unsaved result")
        # the job counts as unsaved when it finishes; the failed write (counted, logged) comes
        # just after it, outside the lock: wait for it (seen under ASan: checked too early)
        c.ok(d.wait_for(lambda: d.metrics().get("myoshare_store_errors_total", 0) >= 2),
             "store errors counted")
        c.ok(d.wait_for(lambda: any(l.get("level") == "error" and l.get("job") == jid
                                    for l in d.log_lines())),
             "the unsaved result is logged as an error")
        for f in ("filler", "filler2"):
            os.unlink(os.path.join(run, f))
        c.eq(d.wait_metric("myoshare_store_unsaved_jobs", 0.0, 30), 0.0,
             "written once there is room (retried)")
        ok = d.submit(SMALL)
        c.eq(d.wait_final(ok)["status"], "succeeded", "submits work again")
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)
        d = Daemon(exe, ["--workers", "1"], data_dir=run)
        doc2 = d.job(jid)
        c.eq(doc2 and doc2["status"], "succeeded", "the retried result survived a restart")
        c.ok(doc2 and close(doc2["result"], doc["result"]) is None, "the same result")
        c.eq(d.stop(), 0, "exit status after the restart")
    finally:
        if d is not None:
            d.kill()
        umount(run)


# ------------------------------------------------------------------ idempotency
def group_idempotency(c, exe, cli, root, s):
    data = os.path.join(mkdtemp("myoshared-idem-"), "data")
    d = Daemon(exe, ["--workers", "1"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready")
        h = {"Idempotency-Key": "order-42"}
        r1 = d.post("/v1/jobs", SMALL, h)
        c.eq(r1.status, 202, "first submit: 202")
        jid = r1.json()["id"]
        # the same body with other spacing and key order is the same canonical request
        same = json.dumps(dict(reversed(list(SMALL.items()))), indent=2)
        r2 = d.post("/v1/jobs", same, h)
        c.eq(r2.status, 200, "same key and request: 200")
        c.eq(r2.header("Location"), f"/v1/jobs/{jid}", "same Location")
        c.eq(r2.json().get("id"), jid, "same job")
        c.ok(not s.errors(r2.json(), "service.schema.json", "job"), "the answer is a job document")
        r3 = d.post("/v1/jobs", dict(SMALL, horizon_s=6), h)
        c.eq(r3.status, 422, "same key, another request: 422")
        c.eq(r3.header("Content-Type"), "application/problem+json", "422 problem")
        c.ok(not s.errors(r3.json(), "problem.schema.json"), "422 schema")
        c.eq([e["pointer"] for e in r3.json().get("errors", [])], ["/headers/Idempotency-Key"],
             "422 points at the header")
        for bad, what in (("", "empty"), ("x" * 256, "256 characters"),
                          ("caf\xe9", "not ASCII"), ("a\x01b", "control character")):
            r = d.post("/v1/jobs", SMALL, {"Idempotency-Key": bad})
            c.eq(r.status, 400, f"key {what}: 400")
            if r.status == 400 and r.header("Content-Type") == "application/problem+json":
                c.eq([e["pointer"] for e in r.json().get("errors", [])],
                     ["/headers/Idempotency-Key"], f"key {what}: pointer")
        c.eq(d.post("/v1/jobs", SMALL, {"Idempotency-Key": "x" * 255}).status, 202,
             "255 characters: accepted")
        # the key is the client's: without one, the same body is a new job
        other = d.submit(SMALL)
        c.ok(other != jid, "no key: a new job")
        # concurrent duplicates: one job
        rs = parallel(lambda _: d.post("/v1/jobs", dict(SMALL, horizon_s=7),
                                       {"Idempotency-Key": "burst"}), range(6))
        codes = sorted(r.status for r in rs)
        c.eq(codes, [200] * 5 + [202], "concurrent same key: one 202, five 200")
        c.eq(len({r.header("Location") for r in rs}), 1, "concurrent same key: one job")
        d.wait_final(jid)
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)
    rows, _ = store_rows(data)
    # an upgrade: the requests stored by a version whose canonical form lacked a field that
    # this one writes with its default (solver.moment_band); the daemon rewrites them at start
    db = sqlite3.connect(f"{data}/myoshare.db")
    try:
        old = db.execute("UPDATE jobs SET request = replace(request, ',\"moment_band\":0.002', '')"
                         " WHERE idem_key IS NOT NULL").rowcount
        db.commit()
    finally:
        db.close()
    c.ok(old >= 3, f"requests made old: {old}")
    d = Daemon(exe, ["--workers", "1"], data_dir=data)
    try:
        r = d.post("/v1/jobs", SMALL, h)
        c.eq(r.status, 200, "after a restart and an upgrade: same key and request still 200")
        c.ok(any(l.get("msg") == "stored requests brought to today's canonical form"
                 and l.get("jobs") == old for l in d.log_lines()),
             "the rewrite is logged with its count")
        c.eq(r.json().get("id"), jid, "after a restart: the same job")
        c.eq(r.json().get("status"), "succeeded", "after a restart: its state")
        c.eq(d.post("/v1/jobs", dict(SMALL, horizon_s=6), h).status, 422,
             "after a restart: another request still 422")
        c.eq(store_rows(data)[0], rows, "no row added by the replays")
    finally:
        c.eq(d.stop(), 0, "exit status after the restart")
        d.check_logs(c)


# ------------------------------------------------------------------ retention
def group_retention(c, exe, cli, root, s):
    data = os.path.join(mkdtemp("myoshared-retain-"), "data")
    d = Daemon(exe, ["--workers", "1", "--max-jobs", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready")
        ids, fresh = [], []
        for i in range(6):
            ids.append(d.submit(dict(SMALL, horizon_s=5 + i)))
            fresh.append(d.wait_final(ids[-1]))
        # --max-jobs 2 caches two in memory; the others come back from the store
        c.ok(d.metrics()["myoshare_jobs_forgotten_total"] >= 3, "evicted from memory")
        doc = d.job(ids[0])
        c.eq(doc and doc["status"], "succeeded", "an evicted job is read from the store")
        c.ok(doc and fresh[0] and doc.get("result") == fresh[0].get("result"),
             "an evicted job's result read back equals the one served when it finished")
        # the result is stored once, in the final event, not also in the jobs row (issue #18)
        db = sqlite3.connect(f"file:{data}/myoshare.db?mode=ro", uri=True)
        try:
            in_rows = db.execute("SELECT count(*) FROM jobs WHERE result IS NOT NULL").fetchone()[0]
            finals = db.execute("SELECT json FROM events WHERE type = 'result'").fetchall()
        finally:
            db.close()
        c.eq(in_rows, 0, "no result is stored a second time in the jobs row")
        c.ok(len(finals) == 6 and all(json.loads(f[0]).get("result", {}).get("indices")
                                      for f in finals), "every final event holds its result")
        ev = events(d, ids[0])
        c.ok(ev and ev[0]["type"] == "queued" and ev[-1]["type"] == "result",
             "its event log too")
    finally:
        c.eq(d.stop(), 0, "exit status")
    # at start: keep the newest 3
    d = Daemon(exe, ["--workers", "1", "--retain-jobs", "3"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready (retain 3)")
        gone = [d.get(f"/v1/jobs/{j}").status for j in ids[:3]]
        kept = [d.get(f"/v1/jobs/{j}").status for j in ids[3:]]
        c.eq(gone, [404] * 3, "the three oldest are deleted at start")
        c.eq(kept, [200] * 3, "the three newest are kept")
        c.eq(store_rows(data)[0], 3, "three rows left")
        c.eq(d.metrics().get("myoshare_jobs_pruned_total"), 3.0, "pruned counted")
        # periodically: two more finished jobs push the oldest out within the interval
        more = [d.submit(dict(SMALL, horizon_s=12 + i)) for i in range(2)]
        for j in more:
            d.wait_final(j)
        c.eq(d.wait_metric("myoshare_jobs_pruned_total", 5.0, 30), 5.0, "pruned while running")
        c.eq([d.get(f"/v1/jobs/{j}").status for j in ids[3:5]], [404, 404],
             "the oldest went first")
        c.eq(d.get(f"/v1/jobs/{more[-1]}").status, 200, "the newest stays")
    finally:
        c.eq(d.stop(), 0, "exit status (retain 3)")
        d.check_logs(c)
    # by age: with --retain-days 0.00001 (0.864 s) every finished job goes at start
    time.sleep(1.0)
    d = Daemon(exe, ["--workers", "1", "--retain-days", "0.00001"], data_dir=data)
    try:
        c.eq(store_rows(data)[0], 0, "every job older than the age limit is deleted")
    finally:
        c.eq(d.stop(), 0, "exit status (retain by age)")
        d.check_logs(c)


GROUPS = {"daemon_kill": group_daemon_kill, "worker_kill": group_worker_kill,
          "store_faults": group_store_faults, "idempotency": group_idempotency,
          "retention": group_retention}

if __name__ == "__main__":
    sys.exit(main(GROUPS, sys.argv))
