#!/usr/bin/python3
"""tests/integration/test_sweeps.py — POST /v1/sweeps of myoshared (issue #19; suite
'integration').

usage: test_sweeps.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

  api   a small sweep (2 objectives x 2 weights) through a daemon with two tokens: 202, its
        job's stream (one variant_started and one variant_finished per variant, then the
        summary; resumed with Last-Event-ID), the summary's rows in request order equal to the
        same variants submitted one by one as plain jobs (every number, to the last digit),
        each row's job serving that variant's full result; the summary as CSV (Accept and
        ?format=csv) read with the csv module equals the JSON; a bad variant is 422 with the
        pointer of the variant's field and nothing is stored; --max-variants: 413 beyond it;
        another token gets 404 for the sweep and its variants; a cancel ends the sweep and
        every unfinished variant
  kill  the daemon SIGKILLed in the middle of a 12-variant sweep and restarted on the same
        --data-dir: every variant ends exactly once (one job each, one final event each, no
        finished variant run again), the summary is complete and equal to a clean run's; and
        SIGTERM in the middle of one: the sweep is left queued, and completes after the restart
  pg    (run by tests/pg/pg_cluster.sh) two daemons on one PostgreSQL queue, 1 worker each:
        the one running a sweep is SIGKILLed and not restarted; the other takes the sweep over
        once its lease ran out, and every variant ends exactly once with a clean run's row
"""
import copy
import csv
import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (SLOW, Daemon, check_problem, close, main, mkdtemp,  # noqa: E402
                         strip_wall_time)

TOKEN_A = "sweep-token-a-0123456789abcdef"
TOKEN_B = "sweep-token-b-0123456789abcdef"
FINAL = ("result", "failed", "cancelled")
NUMBERS = ("objective_value", "endurance_s", "static_endurance_s", "max_moment_residual_nm",
           "max_relative_moment_error", "iterations")

SMALL_SWEEP = {
    "base": {"preset": "elbow-flexors", "objective": {"kind": "activation"}, "horizon_s": 5,
             "discretization": {"intervals": 50}},
    "variants": [{"/objective/kind": "activation"}, {"/objective/kind": "fatigue"}],
    "grid": {"/load/weight_n": [60, 80]},
}


def bearer(token):
    return {"Authorization": f"Bearer {token}"}


def set_pointer(doc, pointer, value):
    """RFC 6901 set, creating missing objects on the way (sweep.h)."""
    keys = [k.replace("~1", "/").replace("~0", "~") for k in pointer.split("/")[1:]]
    node = doc
    for k in keys[:-1]:
        if isinstance(node, list):
            node = node[int(k)]
        else:
            node = node.setdefault(k, {})
    if isinstance(node, list):
        node[int(keys[-1])] = value
    else:
        node[keys[-1]] = value


def expand(sweep):
    """The variants' requests and objects, in the order of sweep.h (variants outer, the grid
    axes after them, the last fastest)."""
    entries = sweep.get("variants", [{}])
    axes = list(sweep.get("grid", {}).items())
    points = [[]]
    for ptr, values in axes:
        points = [p + [(ptr, v)] for p in points for v in values]
    out = []
    for e in entries:
        for p in points:
            req = copy.deepcopy(sweep["base"])
            var = {}
            for ptr, v in list(e.items()) + p:
                set_pointer(req, ptr, v)
                var[ptr] = v
            out.append((req, var))
    return out


def ndjson(d, path, token, extra=None):
    h = bearer(token)
    h.update(extra or {})
    return d.ndjson(path, headers=h)[2]


def post(d, path, body, token):
    h = bearer(token)
    h["Content-Type"] = "application/json"
    return d.request("POST", path, body=body, headers=h)


def listed(d, token):
    r = d.get("/v1/jobs?limit=200", headers=bearer(token))
    return r.json()["jobs"] if r.status == 200 else None


def result_of(d, jid, token):
    r = d.get(f"/v1/jobs/{jid}/result", headers=bearer(token))
    return r.json() if r.status == 200 else None


def check_events(c, s, ev, n, what):
    """One variant_started and one variant_finished per variant, the summary last."""
    c.ok(ev and ev[0]["type"] == "queued" and ev[-1]["type"] == "result",
         f"{what}: queued first, result last: {[e['type'] for e in ev][:3]}...")
    seqs = [e["seq"] for e in ev]
    c.ok(all(a < b for a, b in zip(seqs, seqs[1:])), f"{what}: seq increasing")
    for t in ("variant_started", "variant_finished"):
        idx = sorted(e["index"] for e in ev if e["type"] == t)
        c.eq(idx, list(range(n)), f"{what}: one {t} per variant")
    c.eq(sum(e["type"] in FINAL for e in ev), 1, f"{what}: one final event")
    for e in ev:
        errs = s.errors(e, "service.schema.json", "event")
        c.ok(not errs, f"{what}: {e['type']} event against the schema: {errs[:2]}")
    fin = {e["index"]: e for e in ev if e["type"] == "variant_finished"}
    rows = ev[-1]["result"]["rows"] if ev and "result" in ev[-1] else []
    c.ok(all(fin[r["index"]]["row"] == r for r in rows if r["index"] in fin),
         f"{what}: each variant_finished carries the summary's row")


# ------------------------------------------------------------------ api
def group_api(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-sweeps-")
    tokens = os.path.join(tmp, "tokens")
    with open(tokens, "w") as f:
        f.write(f"{TOKEN_A}\n{TOKEN_B}\n")
    os.chmod(tokens, 0o600)
    help_text = subprocess.run([exe, "--help"], capture_output=True, text=True).stdout
    c.ok("--max-variants" in help_text and "/v1/sweeps" in help_text,
         "myoshared --help tells --max-variants")
    d = Daemon(exe, ["--workers", "2", "--auth-tokens", tokens, "--max-variants", "6"])
    try:
        c.ok(d.wait_ready_auth(TOKEN_A), "ready")
        A, B = TOKEN_A, TOKEN_B
        variants = expand(SMALL_SWEEP)

        # ---- a bad variant: 422 with the pointers, nothing stored ----
        before = listed(d, A)
        bad = copy.deepcopy(SMALL_SWEEP)
        bad["variants"] = [{"/objective/kind": "activation"}, {"/load/weight_n": -5}]
        del bad["grid"]
        r = post(d, "/v1/sweeps", bad, A)
        check_problem(c, s, r, 422, "a bad variant")
        ptrs = [e["pointer"] for e in r.json().get("errors", [])] if r.status == 422 else []
        c.ok("/variants/1/~1load~1weight_n" in ptrs, f"a bad variant: pointer {ptrs}")
        msgs = " ".join(e["message"] for e in r.json().get("errors", [])) if ptrs else ""
        c.ok("variant 1" in msgs and "/load/weight_n" in msgs,
             f"a bad variant: the message names the variant and the field: {msgs!r}")
        bad2 = copy.deepcopy(SMALL_SWEEP)
        bad2["grid"] = {"/load/no_such_field": [1, 2]}
        r = post(d, "/v1/sweeps", bad2, A)
        check_problem(c, s, r, 422, "a pointer to an unknown field")
        ptrs = [e["pointer"] for e in r.json().get("errors", [])] if r.status == 422 else []
        c.ok(any(p.startswith("/grid/~1load~1no_such_field") for p in ptrs),
             f"an unknown field: pointer {ptrs}")
        r = post(d, "/v1/sweeps", "{\"base\": ", A)
        check_problem(c, s, r, 400, "a sweep that is not JSON")
        # ---- the variant limit: 413 beyond --max-variants (6) ----
        big = copy.deepcopy(SMALL_SWEEP)
        big["grid"] = {"/load/weight_n": [50, 55, 60, 65]}  # 2 x 4 = 8
        r = post(d, "/v1/sweeps", big, A)
        check_problem(c, s, r, 413, "more variants than --max-variants")
        ptrs = [e["pointer"] for e in r.json().get("errors", [])] if r.status == 413 else []
        c.eq(ptrs, ["/grid"], "the limit: pointer")
        big = {"base": SMALL_SWEEP["base"], "variants": [{"/horizon_s": 5 + i} for i in range(7)]}
        r = post(d, "/v1/sweeps", big, A)
        check_problem(c, s, r, 413, "a variants list beyond --max-variants")
        ptrs = [e["pointer"] for e in r.json().get("errors", [])] if r.status == 413 else []
        c.eq(ptrs, ["/variants"], "the limit of the list: pointer")
        wide = {"base": SMALL_SWEEP["base"],
                "grid": {f"/discretization/x{i}": [1] for i in range(17)}}
        r = post(d, "/v1/sweeps", wide, A)
        check_problem(c, s, r, 413, "a grid of 17 axes")
        c.eq(listed(d, A), before, "nothing stored by the refused sweeps")

        # ---- the sweep ----
        r = post(d, "/v1/sweeps", SMALL_SWEEP, A)
        c.eq(r.status, 202, f"POST /v1/sweeps: {r.body[:200]!r}")
        sid = r.json()["id"]
        c.eq(r.header("Location"), f"/v1/jobs/{sid}", "Location: the sweep's job")
        c.ok(not s.errors(r.json(), "service.schema.json", "submitted"), "202 body: schema")
        doc = d.wait_final_auth(sid, A, 300)
        c.eq(doc and doc["status"], "succeeded", "the sweep succeeded")
        c.ok(doc and not s.errors(doc, "service.schema.json", "job"),
             f"the sweep's job against the schema: {doc and s.errors(doc, 'service.schema.json', 'job')[:2]}")
        summary = result_of(d, sid, A)
        c.ok(summary and not s.errors(summary, "sweep-summary.schema.json"),
             f"the summary against its schema: {summary and s.errors(summary, 'sweep-summary.schema.json')[:2]}")
        rows = summary["rows"] if summary else []
        c.eq([r["index"] for r in rows], list(range(len(variants))), "rows in request order")
        c.eq([r["variant"] for r in rows], [v for _, v in variants], "each row's variant")
        c.ok(all(r["status"] == "optimal" for r in rows), "every variant optimal")
        # the solve-time histogram (and the Retry-After estimate) counts the variants' jobs,
        # not the sweep's
        m = {}
        for line in d.get("/metrics", headers=bearer(A)).body.decode().splitlines():
            if line and not line.startswith("#"):
                name, _, value = line.rpartition(" ")
                m[name] = float(value)
        c.eq(m.get("myoshare_solve_duration_seconds_count"), float(len(variants)),
             "solves counted: the variants', not the sweep's")
        ev = ndjson(d, f"/v1/jobs/{sid}/events", A)
        check_events(c, s, ev, len(variants), "the sweep's stream")
        c.eq(ev[-1].get("result") if ev else None, summary, "the final event holds the summary")
        # resumed with Last-Event-ID (SSE), and ?after=
        mid = ev[len(ev) // 2]["seq"] if ev else 0
        st, _, sse_ev, _ = d.sse(f"/v1/jobs/{sid}/events",
                                 headers=dict(bearer(A), **{"Last-Event-ID": str(mid)}))
        c.eq([e[2] for e in sse_ev], [e for e in ev if e["seq"] > mid],
             "SSE resumed with Last-Event-ID: the rest of the stream")
        c.ok(all(e[1] == e[2]["type"] and e[0] == str(e[2]["seq"]) for e in sse_ev),
             "SSE: event name and id")
        c.eq(ndjson(d, f"/v1/jobs/{sid}/events?after={mid}", A),
             [e for e in ev if e["seq"] > mid], "?after= resumes too")

        # ---- the same variants one by one, as plain jobs ----
        ids = []
        for req, _ in variants:
            r = post(d, "/v1/jobs", req, A)
            c.eq(r.status, 202, "a variant alone: 202")
            ids.append(r.json()["id"])
        for i, jid in enumerate(ids):
            alone = d.wait_final_auth(jid, A, 300)
            res = alone.get("result") if alone else None
            row = rows[i] if i < len(rows) else {}
            if not c.ok(res is not None, f"variant {i} alone has a result"):
                continue
            c.eq(row.get("indices"), {k: res["indices"][k] for k in
                                      ("exponent", "fatigue_s", "activation_s")},
                 f"variant {i}: the same indices as alone")
            c.eq(row.get("objective_value"), res["solver"]["objective"],
                 f"variant {i}: the same objective")
            c.eq(row.get("endurance_s"), res.get("endurance_s"), f"variant {i}: endurance")
            c.eq(row.get("max_moment_residual_nm"),
                 res["verification"]["max_moment_residual_nm"], f"variant {i}: residual")
            c.eq(row.get("iterations"), res["solver"]["iterations"], f"variant {i}: iterations")
            full = result_of(d, row.get("job"), A)
            diff = close(strip_wall_time(full), strip_wall_time(res)) if full else "missing"
            c.ok(diff is None, f"variant {i}: its job's full result equals the job alone's "
                 f"(differs at {diff})")

        # ---- CSV, by Accept and by ?format=csv ----
        for how, path, h in [("Accept", f"/v1/jobs/{sid}/result", {"Accept": "text/csv"}),
                             ("?format", f"/v1/jobs/{sid}/result?format=csv", {})]:
            r = d.get(path, headers=dict(bearer(A), **h))
            c.eq(r.status, 200, f"CSV by {how}")
            c.ok((r.header("Content-Type") or "").startswith("text/csv"), f"CSV by {how}: type")
            table = list(csv.DictReader(io.StringIO(r.body.decode())))
            c.eq(len(table), len(rows), f"CSV by {how}: one line per row")
            for line, row in zip(table, rows):
                c.eq(int(line["index"]), row["index"], f"CSV {how}: index")
                c.eq(line["job"], row["job"], f"CSV {how}: job")
                c.eq(line["/objective/kind"], row["variant"]["/objective/kind"], "CSV: kind")
                c.eq(float(line["/load/weight_n"]), row["variant"]["/load/weight_n"], "CSV: w")
                c.eq(line["status"], row["status"], f"CSV {how}: status")
                c.eq(float(line["fatigue_s [s]"]), row["indices"]["fatigue_s"], "CSV: fatigue")
                c.eq(float(line["activation_s [s]"]), row["indices"]["activation_s"], "CSV: act")
                c.eq(float(line["objective_value"]), row["objective_value"], "CSV: objective")
                c.eq(float(line["max_moment_residual_nm [N m]"]), row["max_moment_residual_nm"],
                     "CSV: residual")
                c.eq(float(line["wall_time_s [s]"]), row["wall_time_s"], "CSV: wall time")
                c.eq(line["endurance_s [s]"], "" if row["endurance_s"] is None else
                     str(row["endurance_s"]), "CSV: null is an empty cell")
        r = d.get(f"/v1/jobs/{sid}/result?format=sto", headers=bearer(A))
        check_problem(c, s, r, 409, "a sweep's result as .sto")

        # ---- another token: 404 for the sweep and for its variants ----
        for method, path in [("GET", f"/v1/jobs/{sid}"), ("GET", f"/v1/jobs/{sid}/events"),
                             ("GET", f"/v1/jobs/{sid}/result"), ("DELETE", f"/v1/jobs/{sid}"),
                             ("GET", f"/v1/jobs/{rows[0]['job']}/result")]:
            r = d.request(method, path, headers=bearer(B))
            check_problem(c, s, r, 404, f"{method} {path} with another token")
        c.ok(sid not in [j["id"] for j in listed(d, B)], "the sweep is not in B's list")

        # ---- cancel: the sweep and every unfinished variant ----
        slow = {"base": {"preset": "elbow-flexors", "objective": {"kind": "fatigue"},
                         "horizon_s": 20, "discretization": {"intervals": 300 if SLOW == 1 else 100}},
                "grid": {"/horizon_s": [20, 21, 22, 23, 24, 25]}}
        r = post(d, "/v1/sweeps", slow, A)
        c.eq(r.status, 202, "a slower sweep: 202")
        cid = r.json()["id"]
        deadline = time.monotonic() + 120 * SLOW
        while time.monotonic() < deadline:
            doc = d.job_auth(cid, A)
            if doc and doc["last_event"] >= 3:  # queued, started, a variant_started
                break
            time.sleep(0.02)
        r = d.request("DELETE", f"/v1/jobs/{cid}", headers=bearer(A))
        c.ok(r.status in (200, 202), f"DELETE the sweep: {r.status}")
        doc = d.wait_final_auth(cid, A, 300)
        c.eq(doc and doc["status"], "cancelled", "the sweep is cancelled")
        cancelled = result_of(d, cid, A)
        crows = cancelled["rows"] if cancelled else []
        c.eq(len(crows), 6, "a cancelled sweep's summary has every row")
        c.ok(any(r["status"] == "cancelled" for r in crows), "some variants were cancelled")
        c.ok(all(r["status"] in ("optimal", "cancelled") for r in crows),
             f"rows: {[r['status'] for r in crows]}")
        for r in crows:
            if "job" in r:
                child = d.job_auth(r["job"], A)
                c.ok(child and child["status"] in ("succeeded", "cancelled"),
                     f"variant {r['index']}'s job ended: {child and child['status']}")
        n_jobs = len(listed(d, A))
        time.sleep(1.0)
        c.eq(len(listed(d, A)), n_jobs, "no variant is queued after the cancel")
        ev = ndjson(d, f"/v1/jobs/{cid}/events", A)
        c.ok(ev and ev[-1]["type"] == "cancelled" and "result" in ev[-1],
             "the cancelled sweep's stream ends with cancelled, holding the summary")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


# ------------------------------------------------------------------ kill
KILL_SWEEP = {
    "base": {"preset": "elbow-flexors", "objective": {"kind": "fatigue"}, "horizon_s": 6,
             "discretization": {"intervals": 300 if SLOW == 1 else 100}},
    "grid": {"/horizon_s": [6 + 0.25 * i for i in range(12)]},
}


def comparable(rows):
    """Rows without what differs between runs: the wall time and the child's id."""
    return [{k: v for k, v in r.items() if k not in ("wall_time_s", "job")} for r in rows]


def children(data):
    db = sqlite3.connect(f"file:{data}/myoshare.db?mode=ro", uri=True)
    try:
        return db.execute("SELECT id, status, idem_key FROM jobs WHERE idem_key LIKE "
                          "char(9) || 'sweep %'").fetchall()
    finally:
        db.close()


def group_kill(c, exe, cli, root, s):
    n = len(KILL_SWEEP["grid"]["/horizon_s"])
    clean = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(clean.wait_ready(), "clean run: ready")
        sid = clean.post("/v1/sweeps", KILL_SWEEP).json()["id"]
        doc = clean.wait_final(sid, 600)
        c.eq(doc and doc["status"], "succeeded", "clean run: the sweep succeeded")
        want = comparable(doc["result"]["rows"]) if doc and "result" in doc else None
    finally:
        c.eq(clean.stop(), 0, "clean run: exit status")

    data = os.path.join(mkdtemp("myoshared-sweep-kill-"), "data")
    d = Daemon(exe, ["--workers", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready")
        r = d.post("/v1/sweeps", KILL_SWEEP)
        c.eq(r.status, 202, "POST /v1/sweeps")
        sid = r.json()["id"]
        # kill once a few variants ended and others run
        deadline = time.monotonic() + 300 * SLOW
        while time.monotonic() < deadline:
            st = [row[1] for row in children(data)]
            if st.count("succeeded") >= 3 and "running" in st:
                break
            time.sleep(0.02)
        d.signal(signal.SIGKILL)
        c.eq(d.wait_exit(10), -signal.SIGKILL, "the daemon is dead")
    finally:
        d.kill()
        d.log.close()
    before = children(data)
    done = [row[0] for row in before if row[1] == "succeeded"]
    c.ok(len(done) >= 3, f"{len(done)} variants ended before the kill")
    c.ok(len(before) < n or any(row[1] != "succeeded" for row in before),
         "the sweep was not over at the kill")

    d = Daemon(exe, ["--workers", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "restarted: ready")
        doc = d.wait_final(sid, 600)
        c.eq(doc and doc["status"], "succeeded", "the sweep succeeded after the restart")
        rows = doc["result"]["rows"] if doc and "result" in doc else []
        c.eq(len(rows), n, "the summary is complete")
        c.eq(comparable(rows), want, "the summary equals the clean run's")
        after = children(data)
        c.eq(len(after), n, "one job per variant in the store (none submitted twice)")
        c.eq(sorted(k for _, _, k in after), sorted(f"\tsweep {sid} {i}" for i in range(n)),
             "each variant's job under its key")
        c.eq(sorted(r["job"] for r in rows), sorted(j for j, _, _ in after),
             "the rows name those jobs")
        def store_finals():
            db = sqlite3.connect(f"file:{data}/myoshare.db?mode=ro", uri=True)
            try:
                return dict(db.execute(
                    "SELECT job_id, count(*) FROM events WHERE type IN "
                    "('result','failed','cancelled') GROUP BY job_id").fetchall())
            finally:
                db.close()

        # the sweep's end is committed just after it is served (myo_jobs_save)
        finals = d.wait_for(lambda: (lambda f: f if sid in f else None)(store_finals()), 10)
        c.ok(finals and all(finals.get(j) == 1 for j, _, _ in after) and finals.get(sid) == 1,
             f"one final event per variant's job and for the sweep, in the store: {finals}")
        for j, _, _ in after:
            ev = d.ndjson(f"/v1/jobs/{j}/events")[2]
            c.eq(sum(e["type"] in FINAL for e in ev), 1, f"variant job {j}: one final event")
        starts = [l["job"] for l in d.log_lines() if l.get("msg") == "job started"]
        c.ok(not set(starts) & set(done), "no variant that had ended ran again")
        c.eq(len(starts), len(set(starts)), "no variant started twice after the restart")
        ev = d.ndjson(f"/v1/jobs/{sid}/events")[2]
        check_events(c, s, ev, n, "the sweep's stream after the restart")
        c.eq(sum(e["type"] == "started" for e in ev), 2, "the sweep started twice (the kill)")
        c.ok(ev and ev[-1]["seq"] > 1024, "its events after the restart above the reservation")
    finally:
        c.eq(d.stop(), 0, "exit status after the restart")
        d.check_logs(c)

    # the same with SIGTERM: the drain leaves the sweep queued for the next start, that run
    # not counted as an attempt
    data = os.path.join(mkdtemp("myoshared-sweep-drain-"), "data")
    d = Daemon(exe, ["--workers", "2", "--grace-s", "0"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "drain: ready")
        sid = d.post("/v1/sweeps", KILL_SWEEP).json()["id"]
        deadline = time.monotonic() + 300 * SLOW
        while time.monotonic() < deadline:
            if [row[1] for row in children(data)].count("succeeded") >= 2:
                break
            time.sleep(0.02)
        c.eq(d.stop(), 0, "drain: exit status")
        d.check_logs(c)
    finally:
        d.kill()
    db = sqlite3.connect(f"file:{data}/myoshare.db?mode=ro", uri=True)
    row = db.execute("SELECT status, attempts FROM jobs WHERE id = ?", (sid,)).fetchone()
    db.close()
    c.eq(row, ("queued", 0), "drain: the sweep is queued again, the run not counted")
    d = Daemon(exe, ["--workers", "2"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "drain: restarted")
        doc = d.wait_final(sid, 600)
        c.eq(doc and doc["status"], "succeeded", "drain: the sweep succeeded after the restart")
        c.eq(doc and doc["attempts"], 1, "drain: one attempt counted")
        rows = doc["result"]["rows"] if doc and "result" in doc else []
        c.eq(comparable(rows), want, "drain: the summary equals the clean run's")
        c.eq(len(children(data)), n, "drain: one job per variant")
    finally:
        c.eq(d.stop(), 0, "drain: exit status after the restart")
        d.check_logs(c)


# ------------------------------------------------------------------ pg
def psql(url, sql):
    out = subprocess.run(["psql", "-X", "-q", "-At", "-v", "ON_ERROR_STOP=1", "-d", url, "-c",
                          sql], check=True, capture_output=True, text=True).stdout
    return [line.split("|") for line in out.splitlines()]


def group_pg(c, exe, cli, root, s):
    url = os.environ.get("MYO_TEST_PG_URL")
    if not url:
        print("no MYO_TEST_PG_URL (run by tests/pg/pg_cluster.sh): skipped")
        sys.exit(77)
    n = len(KILL_SWEEP["grid"]["/horizon_s"])
    clean = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(clean.wait_ready(), "clean run (SQLite): ready")
        doc = clean.wait_final(clean.post("/v1/sweeps", KILL_SWEEP).json()["id"], 600)
        want = comparable(doc["result"]["rows"]) if doc and "result" in doc else None
    finally:
        c.eq(clean.stop(), 0, "clean run: exit status")
    args = ["--workers", "1", "--store", url, "--lease-s", "3"]
    a, b = Daemon(exe, args, name="a"), Daemon(exe, args, name="b")
    try:
        c.ok(a.wait_ready() and b.wait_ready(), "two daemons ready")
        r = a.post("/v1/sweeps", KILL_SWEEP)
        c.eq(r.status, 202, "POST /v1/sweeps to A")
        sid = r.json()["id"]
        key = "E'\\tsweep %'"

        def children():
            return psql(url, f"SELECT id, status FROM jobs WHERE idem_key LIKE {key}")

        deadline = time.monotonic() + 300 * SLOW
        runner = None
        while time.monotonic() < deadline:
            st = [row[1] for row in children()]
            owner = psql(url, f"SELECT lease_owner FROM jobs WHERE id = '{sid}'")
            runner = owner[0][0] if owner and owner[0][0] else None
            if st.count("succeeded") >= 3 and "running" in st and runner:
                break
            time.sleep(0.05)
        # kill whichever daemon runs the sweep (either may have claimed it)
        ids = {}
        for d in (a, b):
            line = [l for l in d.log_lines() if l.get("msg") == "job store open"]
            ids[d] = line[0].get("daemon") if line else None
        dead = a if ids[a] == runner else b
        alive = b if dead is a else a
        c.ok(runner in ids.values(), f"the sweep runs on one of the daemons ({runner})")
        dead.signal(signal.SIGKILL)
        c.eq(dead.wait_exit(10), -signal.SIGKILL, "the daemon running the sweep is dead")
        doc = alive.wait_final(sid, 600)
        c.eq(doc and doc["status"], "succeeded", "the other daemon finished the sweep")
        rows = doc["result"]["rows"] if doc and "result" in doc else []
        c.eq(comparable(rows), want, "the summary equals the clean run's")
        kids = children()
        c.eq(len(kids), n, "one job per variant in the store (none submitted twice)")
        c.ok(all(st == "succeeded" for _, st in kids), "every variant's job succeeded")
        finals = {j: int(k) for j, k in psql(
            url, "SELECT job_id, count(*) FROM events WHERE type IN ('result','failed',"
            "'cancelled') GROUP BY job_id")}
        c.ok(all(finals.get(j) == 1 for j, _ in kids),
             "one final event per variant's job in the store")
        c.ok(any(l.get("msg") == "sweep started" and l.get("job") == sid
                 for l in alive.log_lines()), "the other daemon started the sweep (took it over)")
        c.eq(alive.stop(), 0, "the other daemon's exit status")
        alive.check_logs(c)
    finally:
        for d in (a, b):
            d.kill()
            if not d.log.closed:
                d.log.close()


if __name__ == "__main__":
    sys.exit(main({"api": group_api, "kill": group_kill, "pg": group_pg}, sys.argv))
