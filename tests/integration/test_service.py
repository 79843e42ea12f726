#!/usr/bin/python3
"""tests/integration/test_service.py — myoshared over real HTTP on 127.0.0.1 (suite 'integration').

usage: test_service.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

Each group starts its own daemons on port 0 (--port-file), so groups are independent; they are
registered as separate meson tests and not run in parallel (they time solves on a 2-core box).
  api          submit, poll, status/result documents, presets, health, metrics, HEAD, 404/405/409
  stream       NDJSON and SSE streams, resume with ?after= and Last-Event-ID, heartbeats, late
               subscribers, POST /v1/solve (NDJSON and SSE), thinning of iteration events
  errors       400, 411, 413, 422, 503 (+ Retry-After) and the problem documents
  equivalence  results identical to `myoshare solve` on the same request (minus wall_time_s)
  concurrency  20 jobs at once on 2 workers; two long jobs overlap in time, same results
  faults       SIGKILL of a worker mid-solve, time limits (library and SIGKILL backstop),
               cancel (running and queued), a client leaving mid-stream
  drain        SIGTERM with jobs running, queued, streaming: 503s, final events, exit 0;
               queued jobs and jobs cut by the grace run after the next start
issue #18 (hostile edges):
  retry        an idempotent retry of an accepted job while the queue is full and while
               draining: 200 with the original Location, never 503
  refuse       requests the solver cannot take are refused with a pointer (a horizon of
               4.9e-324 s, a Fourier omega0_rad_s of 1e308, intervals shorter than 1 us) and a
               result larger than --max-output-values (samples x muscles) is 422
issue #17 (stimulation schedules and exports):
  exports      GET /v1/jobs/{id}/result: the JSON document, CSV and OpenSim .sto by Accept and
               ?format=, parsed and compared value by value with the JSON and byte for byte
               with `myoshare solve --format`; 406, 400, 409 (no result yet), 404 (unknown and
               another token's job), 405, HEAD; the schedules in the result; a rate whose
               updates exceed --max-output-values is 422
"""
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (LONG, SLOW, SMALL, Daemon, check_problem, cli_result, close,  # noqa: E402
                         main, mkdtemp, parallel, strip_wall_time)

FINAL = ("result", "failed", "cancelled")


def check_events(c, schemas, events, what, final="result"):
    """The invariants of a complete event log."""
    if not c.ok(len(events) >= 2, f"{what}: at least queued and a final event ({len(events)})"):
        return
    c.eq(events[0]["type"], "queued", f"{what}: first event")
    c.eq(events[-1]["type"], final, f"{what}: last event")
    seqs = [e["seq"] for e in events]
    c.ok(all(a < b for a, b in zip(seqs, seqs[1:])), f"{what}: seq strictly increasing {seqs[:8]}")
    c.ok(all(e["type"] not in FINAL for e in events[:-1]), f"{what}: final event only at the end")
    bad = [(e["seq"], err) for e in events for err in schemas.errors(e, "service.schema.json", "event")]
    c.ok(not bad, f"{what}: events fail service.schema.json#/$defs/event: {bad[:3]}")


# ------------------------------------------------------------------ api
def group_api(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(d.wait_ready(), "readyz turns 200")
        r = d.get("/livez")
        c.eq(r.status, 200, "livez")
        c.ok(not s.errors(r.json(), "service.schema.json", "livez"), "livez schema")
        r = d.get("/readyz")
        c.ok(not s.errors(r.json(), "service.schema.json", "readyz"), "readyz schema")
        c.eq(r.json()["workers"], 2, "readyz workers")
        r = d.get("/v1/presets")
        c.eq(r.status, 200, "presets")
        errs = s.errors(r.json(), "service.schema.json", "presets")
        c.ok(not errs, f"presets schema: {errs}")
        c.ok(any(p["name"] == "elbow-flexors" for p in r.json()["presets"]), "elbow-flexors preset")

        r = d.post("/v1/jobs", SMALL, {"Content-Type": "application/json"})
        c.eq(r.status, 202, "submit")
        sub = r.json()
        c.ok(not s.errors(sub, "service.schema.json", "submitted"), "submitted schema")
        c.eq(r.header("Location"), f"/v1/jobs/{sub['id']}", "Location header")
        c.eq(sub["status"], "queued", "submitted status")
        doc = d.wait_final(sub["id"])
        c.eq(doc["status"], "succeeded", "job succeeded")
        errs = s.errors(doc, "service.schema.json", "job")
        c.ok(not errs, f"job document schema: {errs}")
        c.ok(doc["started_at"] is not None and doc["finished_at"] is not None, "timestamps")
        c.ok(doc["created_at"] <= doc["started_at"] <= doc["finished_at"], "timestamps ordered")
        c.eq(doc["result"]["solver"]["status"], "optimal", "result solver status")
        c.ok(doc["iterations"] > 0 and doc["progress"] is not None, "progress recorded")
        c.ok(doc["last_event"] >= 3, "last_event")
        c.eq(doc["time_limit_s"], 60, "default time limit")

        # a job polled while queued/running: submit a long job behind nothing and look at once
        jid = d.submit(LONG)
        first = d.job(jid)
        c.ok(first["status"] in ("queued", "running"), f"fresh job status {first['status']}")
        c.ok(first["finished_at"] is None and "result" not in first, "no result yet")
        running = d.wait_status(jid, ("running",), 20)
        c.eq(running and running["status"], "running", "long job runs")
        c.ok(not s.errors(running, "service.schema.json", "job"), "running job schema")

        # HEAD, 404, 405, 409
        r = d.request("HEAD", f"/v1/jobs/{sub['id']}")
        c.eq(r.status, 200, "HEAD job")
        c.eq(r.body, b"", "HEAD has no body")
        r = d.request("HEAD", "/livez")
        c.eq(r.status, 200, "HEAD livez")
        check_problem(c, s, d.get("/v1/jobs/" + "0" * 32), 404, "unknown job")
        check_problem(c, s, d.get("/v1/jobs/" + "0" * 32 + "/events"), 404, "unknown job events")
        check_problem(c, s, d.get("/v1/jobs/not-an-id"), 404, "malformed id")
        check_problem(c, s, d.get("/nope"), 404, "unknown path")
        check_problem(c, s, d.request("DELETE", "/v1/jobs/" + "0" * 32), 404, "DELETE unknown")
        r = d.request("PUT", "/v1/jobs", body="{}")
        check_problem(c, s, r, 405, "PUT /v1/jobs")
        c.eq(r.header("Allow"), "GET, HEAD, POST", "Allow of /v1/jobs")
        r = d.get("/v1/jobs")  # the job list (issue #20; test_page.py, group list)
        c.eq(r.status, 200, "GET /v1/jobs")
        c.ok(sub["id"] in [j["id"] for j in r.json()["jobs"]], "GET /v1/jobs lists the job")
        r = d.post("/livez", "")
        check_problem(c, s, r, 405, "POST /livez")
        c.eq(r.header("Allow"), "GET, HEAD", "Allow of /livez")
        r = d.request("DELETE", f"/v1/jobs/{sub['id']}")
        check_problem(c, s, r, 409, "DELETE of a succeeded job")

        # keep-alive: several requests on one connection
        conn = d.conn()
        for i in range(3):
            conn.request("GET", "/livez")
            resp = conn.getresponse()
            resp.read()
            c.eq(resp.status, 200, f"keep-alive request {i}")
            c.ok((resp.getheader("Connection") or "").lower() != "close", "connection kept")
        conn.close()

        d.wait_final(jid)
        m = d.metrics()
        c.eq(m.get('myoshare_jobs{status="succeeded"}'), 2.0, "metrics: succeeded jobs")
        c.eq(m.get("myoshare_workers"), 2.0, "metrics: workers")
        c.eq(m.get("myoshare_workers_alive"), 2.0, "metrics: workers alive")
        c.eq(m.get("myoshare_queue_depth"), 0.0, "metrics: queue depth")
        c.eq(m.get("myoshare_workers_busy"), 0.0, "metrics: busy")
        c.eq(m.get("myoshare_solve_duration_seconds_count"), 2.0, "metrics: solve histogram")
        c.ok(m.get('myoshare_http_requests_total{code="202"}', 0) >= 2, "metrics: 202 counted")
        c.ok(m.get('myoshare_http_requests_total{code="404"}', 0) >= 4, "metrics: 404 counted")
        for name in ("myoshare_jobs_submitted_total", "myoshare_http_connections",
                     "myoshare_http_streams", 'myoshare_solve_duration_seconds_bucket{le="+Inf"}',
                     "myoshare_ready", "myoshare_queue_capacity"):
            c.ok(name in m, f"metric {name}")
        r = d.get("/metrics")
        c.ok(r.header("Content-Type").startswith("text/plain; version=0.0.4"), "metrics type")
    finally:
        c.eq(d.stop(), 0, "exit status after SIGTERM")
        d.check_logs(c)
    lines = d.log_lines()
    req = [l for l in lines if l.get("msg") == "request"]
    c.ok(req and all({"method", "path", "status", "duration_ms"} <= set(l) for l in req),
         "request log lines carry method, path, status, duration_ms")
    c.ok(any(l.get("job") for l in req if l.get("status") == 202), "submit log names the job")


# ------------------------------------------------------------------ stream
def group_stream(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1", "--heartbeat-s", "0.2"])
    try:
        c.ok(d.wait_ready(), "ready")
        # live NDJSON: subscribe before the job starts (it waits behind a long job)
        blocker = d.submit(LONG)
        jid = d.submit(SMALL)
        st, headers, live = d.ndjson(f"/v1/jobs/{jid}/events", heartbeats=True)
        c.eq(st, 200, "events status")
        c.eq(dict((k.lower(), v) for k, v in headers).get("content-type"),
             "application/x-ndjson", "NDJSON content type")
        beats = [e for e in live if e.get("type") == "heartbeat"]
        events = [e for e in live if e.get("type") != "heartbeat"]
        c.ok(len(beats) >= 1, f"heartbeats while queued behind a long job ({len(beats)})")
        c.ok(all(not s.errors(b, "service.schema.json", "heartbeat") for b in beats),
             "heartbeat schema")
        check_events(c, s, events, "live NDJSON")
        types = [e["type"] for e in events]
        c.ok("started" in types and "iteration" in types, f"started and iterations: {types[:5]}")
        c.eq(events[-1]["status"], "succeeded", "result event status")
        c.ok(all(e["job"] == jid for e in events), "events name the job")
        doc = d.job(jid)
        c.eq(events[-1]["result"], doc["result"], "result event equals the job's result")
        c.eq(events[-1]["seq"], doc["last_event"], "last_event is the final seq")

        # late subscriber: the whole log again
        st, _, late = d.ndjson(f"/v1/jobs/{jid}/events")
        c.eq(late, events, "late subscriber gets the same whole log")

        # resume: ?after=N and Last-Event-ID
        n = events[2]["seq"]
        _, _, after = d.ndjson(f"/v1/jobs/{jid}/events?after={n}")
        c.eq(after, [e for e in events if e["seq"] > n], "?after=N resumes after N")
        _, _, after = d.ndjson(f"/v1/jobs/{jid}/events", {"Last-Event-ID": str(n)})
        c.eq(after, [e for e in events if e["seq"] > n], "Last-Event-ID resumes")
        _, _, none = d.ndjson(f"/v1/jobs/{jid}/events?after={events[-1]['seq']}")
        c.eq(none, [], "after the final event: empty NDJSON stream")
        check_problem(c, s, d.get(f"/v1/jobs/{jid}/events?after=x"), 400, "bad after")
        check_problem(c, s, d.get(f"/v1/jobs/{jid}/events?after=-1"), 400, "negative after")
        check_problem(c, s, d.get(f"/v1/jobs/{jid}/events", {"Last-Event-ID": "y"}), 400,
                      "bad Last-Event-ID")

        # SSE: same events, id: = seq, event: = type
        st, ctype, sse, comments = d.sse(f"/v1/jobs/{jid}/events")
        c.eq(st, 200, "SSE status")
        c.eq(ctype, "text/event-stream", "SSE content type")
        c.eq([e[2] for e in sse], events, "SSE data equals the NDJSON events")
        c.ok(all(e[0] == str(e[2]["seq"]) and e[1] == e[2]["type"] for e in sse),
             "SSE id and event lines")
        st, _, sse2, _ = d.sse(f"/v1/jobs/{jid}/events", {"Last-Event-ID": str(n)})
        c.eq([e[2] for e in sse2], [e for e in events if e["seq"] > n], "SSE Last-Event-ID resume")
        st, _, sse3, _ = d.sse(f"/v1/jobs/{jid}/events?after={n}")
        c.eq([e[2] for e in sse3], [e for e in events if e["seq"] > n], "SSE ?after resume")
        st, _, sse4, _ = d.sse(f"/v1/jobs/{jid}/events", {"Last-Event-ID": str(events[-1]["seq"])})
        c.eq((st, sse4), (204, []), "SSE past the end of a finished job: 204 (EventSource stops)")
        st, _, _, _ = d.sse(f"/v1/jobs/{jid}/events", {"Accept": "text/event-stream;q=0, */*"})
        c.eq(st, 200, "q=0 for SSE falls back to NDJSON")

        # live SSE with heartbeats (comments) and a resume in the middle of a running job
        d.wait_final(blocker)
        blocker2 = d.submit(LONG)
        jid2 = d.submit(SMALL)
        st, _, sse5, comments = d.sse(f"/v1/jobs/{jid2}/events")
        c.ok(comments >= 1, f"SSE heartbeats are comments ({comments})")
        check_events(c, s, [e[2] for e in sse5], "live SSE")

        # a stream opened mid-solve of the long job, and a resume from its middle
        d.wait_final(blocker2)
        long_id = d.submit(LONG)
        d.wait_status(long_id, ("running",))
        conn, resp = d.stream(f"/v1/jobs/{long_id}/events")
        got = []
        while len(got) < 6:
            line = resp.readline()
            if not line:
                break
            obj = json.loads(line)
            if obj["type"] != "heartbeat":
                got.append(obj)
        conn.close()
        cut = got[-1]["seq"]
        _, _, rest = d.ndjson(f"/v1/jobs/{long_id}/events?after={cut}")
        whole = got + rest
        check_events(c, s, whole, "stream resumed mid-solve")
        _, _, full = d.ndjson(f"/v1/jobs/{long_id}/events")
        c.eq(whole, full, "first part + resumed part = the whole log")

        # POST /v1/solve: NDJSON, Location, then the same as the job's log
        st, headers, items = d.ndjson("/v1/solve", method="POST", body=SMALL)
        c.eq(st, 200, "solve status")
        hd = dict((k.lower(), v) for k, v in headers)
        c.eq(hd.get("content-type"), "application/x-ndjson", "solve content type")
        items = [e for e in items if e.get("type") != "heartbeat"]
        check_events(c, s, items, "solve NDJSON")
        sid = items[0]["job"]
        c.eq(hd.get("location"), f"/v1/jobs/{sid}", "solve Location")
        c.eq(d.job(sid)["status"], "succeeded", "solve job succeeded")
        st, ctype, sitems, _ = d.sse("/v1/solve", method="POST", body=SMALL)
        c.eq((st, ctype), (200, "text/event-stream"), "solve as SSE")
        check_events(c, s, [e[2] for e in sitems], "solve SSE")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # thinning: a long job with --max-events 16 keeps at most ~16 iteration events, spread
    # over the whole solve, never loses the final event, and a live reader still sees them all
    d = Daemon(exe, ["--workers", "1", "--max-events", "16"])
    try:
        c.ok(d.wait_ready(), "ready (thinning)")
        jid = d.submit(LONG)
        _, _, live = d.ndjson(f"/v1/jobs/{jid}/events")
        live_it = [e for e in live if e["type"] == "iteration"]
        _, _, late = d.ndjson(f"/v1/jobs/{jid}/events")
        check_events(c, s, late, "thinned log")
        it = [e for e in late if e["type"] == "iteration"]
        doc = d.job(jid)
        c.ok(doc["iterations"] > 40, f"the long job iterates ({doc['iterations']})")
        c.ok(0 < len(it) <= 17, f"thinned to at most max-events ({len(it)})")
        c.ok(it and it[0]["iteration"] == 0, "thinning keeps the first iteration")
        c.ok(it and it[-1]["iteration"] >= doc["iterations"] // 2,
             "thinned events span the solve")
        c.ok(len(live_it) >= len(it), "a live reader saw at least as many")
        c.eq(late[-1]["type"], "result", "final event kept")
    finally:
        c.eq(d.stop(), 0, "exit status (thinning)")
        d.check_logs(c)


# ------------------------------------------------------------------ errors
def group_errors(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1", "--queue-size", "1", "--max-body-bytes", "4096"])
    try:
        c.ok(d.wait_ready(), "ready")
        # 400: not JSON, with the parse pointer
        doc = check_problem(c, s, d.post("/v1/jobs", '{"preset": "elbow-flexors",'), 400,
                            "truncated JSON")
        c.ok(doc and "byte offset" in doc["errors"][0]["message"], "parse error names the offset")
        check_problem(c, s, d.post("/v1/jobs", ""), 400, "empty body")
        check_problem(c, s, d.post("/v1/solve", "[1,"), 400, "solve: malformed")
        # 422: every invalid example, with the pointer cases.json expects
        inv = os.path.join(root, "api", "examples", "invalid")
        with open(os.path.join(inv, "cases.json")) as f:
            cases = json.load(f)
        for name, case in sorted(cases.items()):
            with open(os.path.join(inv, name), "rb") as f:
                body = f.read()
            if len(body) > 4096:
                continue
            doc = check_problem(c, s, d.post("/v1/jobs", body), 422, f"invalid/{name}")
            c.ok(doc and any(e["pointer"] == case["pointer"] for e in doc.get("errors", [])),
                 f"invalid/{name}: pointer {case['pointer']}")
        check_problem(c, s, d.post("/v1/solve", {"preset": "nope"}), 422, "solve: invalid")
        # 422: the task profile rules the schema cannot say, with their pointers
        duty = [{"duration_s": 5, "fraction": 1}, {"duration_s": 5, "fraction": 0}]
        for profile, pointer in (
                ({"phases": [{"duration_s": 3000, "fraction": 1}, {"duration_s": 3000,
                                                                   "weight_n": 0}]},
                 "/load/profile/phases"),
                ({"phases": duty}, "/load/profile/phases"),
                ({"phases": [dict(p, duration_s=0.05) for p in duty], "repeat": True},
                 "/discretization/intervals")):
            req = dict(SMALL, load={"profile": profile}, horizon_s=30)
            doc = check_problem(c, s, d.post("/v1/jobs", req), 422, f"profile {pointer}")
            c.ok(doc and any(e["pointer"] == pointer for e in doc.get("errors", [])),
                 f"profile: pointer {pointer}")
        # 413: over --max-body-bytes, refused before the body is read
        big = json.dumps(dict(SMALL, pad="x" * 5000))
        doc = check_problem(c, s, d.post("/v1/jobs", big), 413, "body over the limit")
        c.ok(doc and doc.get("errors") and "4096" in doc["errors"][0]["message"],
             "413 names the limit")
        check_problem(c, s, d.post("/v1/solve", big), 413, "solve: body over the limit")
        # 415: a body declared as anything but application/json is refused before it is read,
        # with Accept-Post; nothing is accepted. curl --data sends form-urlencoded; a +json
        # type names another format (merge-patch is not a job).
        submitted = d.metrics().get("myoshare_jobs_submitted_total")
        for path in ("/v1/jobs", "/v1/solve"):
            for ctype in ("text/plain", "application/xml", "application/x-www-form-urlencoded",
                          "application/merge-patch+json", "application/jsonx", ""):
                r = d.post(path, SMALL, {"Content-Type": ctype})
                what = f"{path} as {ctype or 'an empty Content-Type'}"
                doc = check_problem(c, s, r, 415, what)
                c.eq(r.header("Accept-Post"), "application/json", f"{what}: Accept-Post")
                c.ok(doc and [e["pointer"] for e in doc.get("errors", [])]
                     == ["/headers/Content-Type"], f"{what}: pointer /headers/Content-Type")
        c.eq(d.metrics().get("myoshare_jobs_submitted_total"), submitted,
             "no job accepted from a 415")
        # application/json in any case and with parameters, or no Content-Type at all (read
        # as JSON), is taken
        for ctype in ("application/json; charset=utf-8", "Application/JSON", None):
            r = d.post("/v1/jobs", SMALL, {"Content-Type": ctype} if ctype else {})
            c.eq(r.status, 202, f"submit as {ctype}")
            if r.status == 202:
                d.wait_final(r.json()["id"])
        st, _, items = d.ndjson("/v1/solve", method="POST", body=SMALL,
                                headers={"Content-Type": "application/json;charset=UTF-8"})
        c.ok(st == 200 and items and items[-1]["type"] == "result",
             f"solve as application/json;charset=UTF-8: {st}")
        # 411 and 400 for the framing, on raw sockets
        st, body = d.raw(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        c.eq(st, 411, "no Content-Length")
        c.ok(b'"status":411' in body, "411 problem body")
        chunk = json.dumps(SMALL).encode()
        st, body = d.raw(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n"
                         b"Connection: close\r\n\r\n" + b"%x\r\n" % len(chunk) + chunk +
                         b"\r\n0\r\n\r\n")
        c.eq(st, 411, "chunked upload")
        st, body = d.raw(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n"
                         b"Connection: close\r\n\r\n0\r\n\r\n")
        c.eq(st, 400, "unsupported transfer encoding")
        # 503: queue full (1 worker busy, 1 queued), with Retry-After
        running = d.submit(LONG)
        d.wait_status(running, ("running",))
        queued = d.submit(SMALL)
        r = d.post("/v1/jobs", SMALL)
        doc = check_problem(c, s, r, 503, "queue full")
        ra = r.header("Retry-After")
        c.ok(ra is not None and ra.isdigit() and 1 <= int(ra) <= 60, f"Retry-After {ra}")
        check_problem(c, s, d.post("/v1/solve", SMALL), 503, "solve: queue full")
        m = d.metrics()
        c.eq(m.get('myoshare_jobs_rejected_total{reason="queue_full"}'), 2.0, "rejections counted")
        c.eq(m.get("myoshare_queue_depth"), 1.0, "queue depth 1")
        c.eq(d.wait_final(queued)["status"], "succeeded", "the queued job runs after")
        c.eq(d.job(running)["status"], "succeeded", "the long job succeeded")
        # a request asking for more time than --job-time-limit-s is capped, not refused
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)
    d = Daemon(exe, ["--workers", "1", "--job-time-limit-s", "7"])
    try:
        c.ok(d.wait_ready(), "ready (cap)")
        jid = d.submit(dict(SMALL, solver={"time_limit_s": 100}))
        c.eq(d.wait_final(jid)["time_limit_s"], 7, "time limit capped to --job-time-limit-s")
        # a limit of the library (not the daemon) is a 422 with the pointer
        doc = check_problem(c, s, d.post("/v1/jobs", dict(SMALL, solver={"time_limit_s": 1e6})),
                            422, "time limit above the library's maximum")
        # a request to an unknown path with a body is answered at once (connection closes)
        check_problem(c, s, d.post("/v1/nope", "{}"), 404, "POST to an unknown path")
        # a stalled request (half a header) is closed by the connection timeout
    finally:
        c.eq(d.stop(), 0, "exit status (cap)")
        d.check_logs(c)
    d = Daemon(exe, ["--workers", "1", "--connection-timeout-s", "1",
                     "--max-connections-per-ip", "3"])
    try:
        c.ok(d.wait_ready(), "ready (timeouts)")
        # the command line: a port in use (this daemon's) exits 1 with a log line; --help 0;
        # a bad flag or value 2 with the usage on stderr
        r = subprocess.run([exe, "--listen", f"127.0.0.1:{d.port}", "--workers", "1"],
                           capture_output=True, timeout=30 * SLOW)
        c.eq(r.returncode, 1, "address in use: exit 1")
        c.ok(b"cannot start the HTTP server" in r.stderr, f"address in use logged: {r.stderr[-300:]!r}")
        r = subprocess.run([exe, "--help"], capture_output=True, timeout=10)
        c.ok(r.returncode == 0 and b"--max-connections-per-ip" in r.stdout, "--help")
        r = subprocess.run([exe, "--version"], capture_output=True, timeout=10)
        c.ok(r.returncode == 0 and r.stdout.startswith(b"myoshared "), "--version")
        for bad in (["--workers", "0"], ["--frobnicate"], ["--queue-size"], ["--listen", "nope"],
                    ["--grace-s", "x"], ["--log-level", "loud"]):
            r = subprocess.run([exe] + bad, capture_output=True, timeout=10)
            want = 1 if bad[0] == "--listen" else 2
            c.eq(r.returncode, want, f"{' '.join(bad)}: exit status")
        sk = socket.create_connection(("127.0.0.1", d.port), timeout=10 * SLOW)
        sk.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n")  # never finished
        t0 = time.monotonic()
        try:
            data = sk.recv(100)
        except OSError:
            data = b""
        dt = time.monotonic() - t0
        c.ok(data == b"" and dt < 5 * SLOW, f"half a header is dropped by the timeout ({dt:.1f} s)")
        sk.close()
    finally:
        c.eq(d.stop(), 0, "exit status (timeouts)")
        d.check_logs(c)
    # per-address limit: the 4th simultaneous connection is closed at once. A daemon of its own
    # with a connection timeout no loaded machine reaches: with 1 s the three idle connections
    # were sometimes closed before the 4th arrived, and the 4th was served
    d = Daemon(exe, ["--workers", "1", "--connection-timeout-s", "60",
                     "--max-connections-per-ip", "3"])
    try:
        c.ok(d.wait_ready(), "ready (per-address limit)")

        def alive(k):
            # an accepted idle connection has nothing to read; a refused one is closed at once
            k.settimeout(0.05)
            try:
                return k.recv(1) != b""
            except socket.timeout:
                return True
            except OSError:
                return False
            finally:
                k.settimeout(5)

        # the three must all be accepted: the server may still count the connection of the
        # last /readyz poll for a moment (seen under ASan), and then refuses one of them
        for _ in range(10):
            socks = [socket.create_connection(("127.0.0.1", d.port), timeout=5) for _ in range(3)]
            time.sleep(0.2)
            if all(alive(k) for k in socks):
                break
            for k in socks:
                k.close()
            time.sleep(0.5)
        extra = socket.create_connection(("127.0.0.1", d.port), timeout=5)
        try:
            extra.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
            data = extra.recv(100)
        except OSError:
            data = b""
        c.eq(data, b"", "connection beyond --max-connections-per-ip is closed")
        extra.close()
        for k in socks:
            k.close()
        def livez():
            try:
                return d.get("/livez").status == 200
            except OSError:  # closed by the limit: the daemon has not seen the closes yet
                return False

        c.ok(d.wait_for(livez), "serving again once they are gone")
    finally:
        c.eq(d.stop(), 0, "exit status (per-address limit)")
        d.check_logs(c)


# ------------------------------------------------------------------ equivalence
def group_equivalence(c, exe, cli, root, s):
    tmp = mkdtemp("myoshared-eq-")
    requests = {"small": SMALL, "static": dict(SMALL, objective={"kind": "static_activation"})}
    for name in ("paper-activation.json", "paper-fatigue.json", "fes-reverse.json",
                 "preset-rest.json", "paper-activation-fourier.json", "duty-cycle.json"):
        with open(os.path.join(root, "api", "examples", name)) as f:
            requests[name] = json.load(f)
    d = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(d.wait_ready(), "ready")
        ids = {name: d.submit(req) for name, req in requests.items()}
        for name, req in requests.items():
            want = cli_result(cli, req, tmp)
            doc = d.wait_final(ids[name], 300)
            c.eq(doc["status"], "succeeded", f"{name}: job status")
            errs = s.errors(doc["result"], "result.schema.json")
            c.ok(not errs, f"{name}: result schema {errs[:2]}")
            diff = close(strip_wall_time(doc["result"]), strip_wall_time(want))
            c.ok(diff is None, f"{name}: daemon result identical to myoshare solve's (minus "
                               f"wall_time_s); first difference at {diff}")
            _, _, events = d.ndjson(f"/v1/jobs/{ids[name]}/events")
            c.eq(events[-1]["result"], doc["result"], f"{name}: streamed result == job result")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


# ------------------------------------------------------------------ concurrency
def group_concurrency(c, exe, cli, root, s):
    tmp = mkdtemp("myoshared-cc-")
    d = Daemon(exe, ["--workers", "2", "--queue-size", "64"])
    try:
        c.ok(d.wait_ready(), "ready")
        t0 = time.monotonic()
        ids = parallel(d.submit, [SMALL] * 20)
        c.eq(len(set(ids)), 20, "20 distinct ids")
        docs = [d.wait_final(i) for i in ids]
        c.ok(all(doc["status"] == "succeeded" for doc in docs),
             f"20 jobs at once all succeed: {[doc['status'] for doc in docs if doc['status'] != 'succeeded']}")
        first = strip_wall_time(docs[0]["result"])
        diffs = [close(strip_wall_time(doc["result"]), first) for doc in docs]
        c.ok(all(x is None for x in diffs), f"the 20 results are identical: {diffs}")
        print(f"20 small jobs on 2 workers: {time.monotonic() - t0:.2f} s", flush=True)
        m = d.metrics()
        c.eq(m.get('myoshare_jobs_finished_total{status="succeeded"}'), 20.0, "finished counted")
        c.eq(m.get("myoshare_workers_spawned_total"), 2.0, "no worker was replaced")

        # two long jobs at once: their running intervals overlap; results as when run alone
        alone = strip_wall_time(cli_result(cli, LONG, tmp))
        other = dict(LONG, objective={"kind": "fatigue", "exponent": 2})
        alone2 = strip_wall_time(cli_result(cli, other, tmp))
        a, b = parallel(d.submit, [LONG, other])
        da, db = d.wait_final(a, 300), d.wait_final(b, 300)
        c.eq((da["status"], db["status"]), ("succeeded", "succeeded"), "both long jobs succeed")
        overlap = max(da["started_at"], db["started_at"]) < min(da["finished_at"], db["finished_at"])
        c.ok(overlap, f"running intervals overlap: {da['started_at']}..{da['finished_at']} and "
                      f"{db['started_at']}..{db['finished_at']}")
        diff = close(strip_wall_time(da["result"]), alone)
        c.ok(diff is None, f"long job 1: same result as alone ({diff})")
        diff = close(strip_wall_time(db["result"]), alone2)
        c.ok(diff is None, f"long job 2: same result as alone ({diff})")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


# ------------------------------------------------------------------ faults
def group_faults(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "2", "--kill-grace-s", "1", "--heartbeat-s", "0.3"])
    try:
        c.ok(d.wait_ready(), "ready")
        c.eq(d.wait_metric("myoshare_workers_ready", 2.0), 2.0, "both workers ready")
        # SIGKILL the worker of a running job
        jid = d.submit(LONG)
        pid = d.worker_pid(jid)
        c.ok(pid is not None, "worker pid in the log")
        d.wait_status(jid, ("running",))
        time.sleep(0.3)
        os.kill(pid, signal.SIGKILL)
        # the job is queued again and runs to the end on a new worker (--max-attempts)
        doc = d.wait_final(jid, 60)
        c.eq(doc["status"], "succeeded", "killed worker: job re-run and succeeded")
        c.eq(doc["attempts"], 2, "killed worker: second attempt")
        c.ok(not s.errors(doc, "service.schema.json", "job"), "re-run job schema")
        _, _, ev = d.ndjson(f"/v1/jobs/{jid}/events")
        check_events(c, s, ev, "killed worker's job", final="result")
        c.eq(sum(e["type"] == "started" for e in ev), 2, "two started events")
        c.ok(any("signal 9" in l.get("error", "") for l in d.log_lines()
                 if l.get("msg") == "job re-queued"), "the re-queue is logged with the signal")
        c.eq(d.metrics().get("myoshare_jobs_requeued_total"), 1.0, "re-queue counted")
        c.eq(d.wait_metric("myoshare_workers_ready", 2.0), 2.0, "pool back to 2 workers")
        c.eq(d.metrics().get('myoshare_worker_restarts_total{reason="crash"}'), 1.0,
             "restart counted as crash")
        nxt = d.submit(SMALL)
        c.eq(d.wait_final(nxt)["status"], "succeeded", "the next job succeeds")

        # cancel a running job: it stops at its next iteration, the worker lives on
        spawned = d.metrics()["myoshare_workers_spawned_total"]
        jid = d.submit(LONG)
        d.wait_status(jid, ("running",))
        deadline = time.monotonic() + 20 * SLOW
        while time.monotonic() < deadline and d.job(jid)["iterations"] < 3:
            time.sleep(0.02)
        t0 = time.monotonic()
        r = d.request("DELETE", f"/v1/jobs/{jid}")
        c.eq(r.status, 202, "DELETE running job: 202")
        c.ok(r.json()["cancel_requested"], "cancel_requested in the answer")
        doc = d.wait_final(jid, 30)
        dt = time.monotonic() - t0
        c.eq(doc["status"], "cancelled", "cancelled")
        c.ok(dt < 1.0 * SLOW, f"stopped at the next iteration ({dt:.2f} s)")
        c.eq(doc.get("result", {}).get("solver", {}).get("status"), "cancelled",
             "result says cancelled")
        _, _, ev = d.ndjson(f"/v1/jobs/{jid}/events")
        check_events(c, s, ev, "cancelled job", final="cancelled")
        c.eq(d.request("DELETE", f"/v1/jobs/{jid}").status, 200, "DELETE again: 200")
        c.eq(d.metrics()["myoshare_workers_spawned_total"], spawned, "cancel kept the worker")

        # cancel a queued job: at once
        b1, b2 = d.submit(LONG), d.submit(LONG)
        q = d.submit(SMALL)
        r = d.request("DELETE", f"/v1/jobs/{q}")
        c.eq(r.status, 200, "DELETE queued job: 200")
        c.eq(r.json()["status"], "cancelled", "queued job cancelled at once")
        c.eq(r.json()["started_at"], None, "never started")
        for x in (b1, b2):
            d.request("DELETE", f"/v1/jobs/{x}")
            d.wait_final(x, 30)

        # a client leaving an events stream mid-solve costs nothing
        jid = d.submit(LONG)
        conn, resp = d.stream(f"/v1/jobs/{jid}/events")
        for _ in range(4):
            resp.readline()
        conn.sock.shutdown(socket.SHUT_RDWR)
        conn.close()
        c.eq(d.wait_metric("myoshare_http_streams", 0.0, 10), 0.0, "the stream is gone")
        c.eq(d.wait_final(jid)["status"], "succeeded", "the job went on and succeeded")
        c.eq(d.get("/livez").status, 200, "daemon alive")
        # ... but leaving POST /v1/solve cancels its job (nobody waits for it)
        conn, resp = d.stream("/v1/solve", method="POST", body=LONG)
        first = json.loads(resp.readline())
        sid = first["job"]
        d.wait_status(sid, ("running",))
        conn.sock.shutdown(socket.SHUT_RDWR)
        conn.close()
        doc = d.wait_final(sid, 30)
        c.eq(doc["status"], "cancelled", "leaving /v1/solve cancels the job")
        c.eq(d.wait_metric("myoshare_http_streams", 0.0, 10), 0.0, "solve stream gone")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # time limits: the library's own deadline (result kept), then the SIGKILL backstop
    d = Daemon(exe, ["--workers", "1", "--kill-grace-s", "0.5"])
    try:
        c.ok(d.wait_ready(), "ready (time limits)")
        jid = d.submit(dict(LONG, solver={"time_limit_s": 0.5}))
        doc = d.wait_final(jid, 30)
        c.eq(doc["status"], "failed", "time limit: failed")
        c.eq(doc["error"]["reason"], "time_limit", "reason time_limit (library)")
        c.eq(doc.get("result", {}).get("solver", {}).get("status"), "time_limit",
             "result says time_limit")
        c.eq(d.metrics()["myoshare_workers_spawned_total"], 1.0, "library deadline: worker kept")
        # a worker that overruns (stopped: it cannot reach its own deadline) is killed
        jid = d.submit(dict(LONG, solver={"time_limit_s": 1}))
        pid = d.worker_pid(jid)
        d.wait_status(jid, ("running",))
        os.kill(pid, signal.SIGSTOP)
        t0 = time.monotonic()
        doc = d.wait_final(jid, 30)
        dt = time.monotonic() - t0
        c.eq(doc["status"], "failed", "overrun: failed")
        c.eq(doc["error"]["reason"], "time_limit", "overrun: reason time_limit")
        c.ok("killed" in doc["error"]["message"], f"overrun message: {doc['error']['message']}")
        c.ok(dt < 5 * SLOW, f"killed about time limit + grace after the start ({dt:.2f} s)")
        c.eq(d.wait_metric("myoshare_workers_ready", 1.0), 1.0, "worker replaced")
        m = d.metrics()
        c.eq(m.get('myoshare_worker_restarts_total{reason="time_limit"}'), 1.0,
             "restart counted as time_limit")
        c.eq(m.get('myoshare_jobs_failed_total{reason="time_limit"}'), 2.0, "failures counted")
        nxt = d.submit(SMALL)
        c.eq(d.wait_final(nxt)["status"], "succeeded", "next job after the kill succeeds")
        # a worker that ignores a cancel (stopped) is killed kill-grace later: cancelled
        jid = d.submit(LONG)
        pid = d.worker_pid(jid)
        d.wait_status(jid, ("running",))
        os.kill(pid, signal.SIGSTOP)
        c.eq(d.request("DELETE", f"/v1/jobs/{jid}").status, 202, "DELETE stuck job")
        doc = d.wait_final(jid, 30)
        c.eq(doc["status"], "cancelled", "stuck worker: job cancelled anyway")
        c.eq(d.wait_metric("myoshare_workers_ready", 1.0), 1.0, "stuck worker replaced")
        c.eq(d.metrics().get('myoshare_worker_restarts_total{reason="cancel"}'), 1.0,
             "restart counted as cancel")
    finally:
        c.eq(d.stop(), 0, "exit status (time limits)")
        d.check_logs(c)


# ------------------------------------------------------------------ drain
def group_drain(c, exe, cli, root, s):
    # running jobs finish within the grace; streams get their final event; exit 0
    data = os.path.join(mkdtemp("myoshared-drain-"), "data")
    d = Daemon(exe, ["--workers", "1", "--grace-s", "60"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready")
        run = d.submit(LONG)
        d.wait_status(run, ("running",))
        queued = d.submit(SMALL)
        box = {}

        def read_stream():
            box["events"] = d.ndjson(f"/v1/jobs/{run}/events")[2]

        def read_solve():
            box["solve"] = d.ndjson("/v1/solve", method="POST", body=SMALL)

        t = threading.Thread(target=read_stream)
        t.start()
        time.sleep(0.2)
        d.signal(signal.SIGTERM)
        time.sleep(0.3)
        r = d.get("/readyz")
        check_problem(c, s, r, 503, "readyz while draining")
        check_problem(c, s, d.post("/v1/jobs", SMALL), 503, "submit while draining")
        check_problem(c, s, d.post("/v1/solve", SMALL), 503, "solve while draining")
        c.eq(d.get("/livez").status, 200, "livez while draining")
        doc = d.job(queued)
        c.eq(doc and doc["status"], "queued", "a queued job stays queued through the drain")
        t.join(60 * SLOW)
        ev = box.get("events", [])
        ev = [e for e in ev if e.get("type") != "heartbeat"]
        check_events(c, s, ev, "stream across the drain")
        c.eq(d.wait_exit(60), 0, "exit 0 after the drain")
    finally:
        d.stop()
        d.check_logs(c)
    msgs = [l.get("msg") for l in d.log_lines()]
    c.ok("draining" in msgs and "drained" in msgs and "stopped" in msgs, f"drain logged: {msgs[-6:]}")
    # ... and runs after the next start on the same job store
    d = Daemon(exe, ["--workers", "1"], data_dir=data)
    try:
        doc = d.wait_final(queued)
        c.eq(doc and doc["status"], "succeeded", "the queued job ran after the restart")
        c.eq(doc and doc["attempts"], 1, "once")
    finally:
        c.eq(d.stop(), 0, "exit status after the restart")
        d.check_logs(c)

    # the grace ends before the job: its worker is killed, the job is left queued in the store
    # (that run not counted as an attempt); its stream ends without a final event
    d = Daemon(exe, ["--workers", "1", "--grace-s", "0.5"], data_dir=data)
    try:
        c.ok(d.wait_ready(), "ready (short grace)")
        run = d.submit(LONG)
        d.wait_status(run, ("running",))
        box = {}
        t = threading.Thread(target=lambda: box.update(ev=d.ndjson(f"/v1/jobs/{run}/events")[2]))
        t.start()
        time.sleep(0.2)
        t0 = time.monotonic()
        d.signal(signal.SIGTERM)
        t.join(30 * SLOW)
        rc = d.wait_exit(30)
        dt = time.monotonic() - t0
        c.eq(rc, 0, "exit 0 after a short grace")
        c.ok(dt < 6 * SLOW, f"exits soon after the grace ({dt:.2f} s)")
        ev = [e for e in box.get("ev", []) if e.get("type") != "heartbeat"]
        c.ok(ev and ev[0]["type"] == "queued" and all(e["type"] not in FINAL for e in ev),
             f"stream cut by the grace: no final event {[e['type'] for e in ev][-3:]}")
        c.ok(any(l.get("msg") == "job left for the next start" and l.get("job") == run
                 for l in d.log_lines()), "logged: left for the next start")
    finally:
        d.stop()
        d.check_logs(c)
    d = Daemon(exe, ["--workers", "1"], data_dir=data)
    try:
        last = ev[-1]["seq"] if ev else 0
        _, _, more = d.ndjson(f"/v1/jobs/{run}/events?after={last}")
        c.ok(more and more[-1]["type"] == "result" and more[0]["seq"] > last,
             f"the stream resumed after the restart ends with the result: "
             f"{[e['type'] for e in more][:3]}")
        doc = d.wait_final(run)
        c.eq(doc and doc["status"], "succeeded", "the cut job ran again after the restart")
        c.eq(doc and doc["attempts"], 1, "the cut run did not count as an attempt")
    finally:
        c.eq(d.stop(), 0, "exit status after the second restart")
        d.check_logs(c)


# ------------------------------------------------------------------ issue #18
def group_retry(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1", "--queue-size", "1", "--grace-s", "600"])
    try:
        c.ok(d.wait_ready(), "ready")
        running = d.submit(LONG)
        d.wait_status(running, ("running",))
        key = {"Idempotency-Key": "retry-18"}
        r1 = d.post("/v1/jobs", SMALL, key)
        c.eq(r1.status, 202, "the keyed job is accepted (queued)")
        loc = r1.header("Location")
        check_problem(c, s, d.post("/v1/jobs", SMALL), 503, "queue full: a new job")
        r2 = d.post("/v1/jobs", SMALL, key)
        c.eq(r2.status, 200, "queue full: the retry of the accepted job")
        c.eq(r2.header("Location"), loc, "queue full: the retry's Location")
        r3 = d.post("/v1/jobs", dict(SMALL, horizon_s=6), key)
        c.eq(r3.status, 422, "queue full: the key with another request")
        m = d.metrics()
        c.eq(m.get('myoshare_jobs_rejected_total{reason="queue_full"}'), 1.0,
             "only the new job counted as rejected")
        d.signal(signal.SIGTERM)
        c.ok(d.wait_for(lambda: d.get("/readyz").status == 503, 10), "draining")
        r4 = d.post("/v1/jobs", SMALL, key)
        c.eq(r4.status, 200, "draining: the retry of the accepted job")
        c.eq(r4.header("Location"), loc, "draining: the retry's Location")
        check_problem(c, s, d.post("/v1/jobs", SMALL, {"Idempotency-Key": "new-18"}), 503,
                      "draining: a new keyed job")
        check_problem(c, s, d.post("/v1/jobs", SMALL), 503, "draining: a new job")
        d.request("DELETE", f"/v1/jobs/{running}")
        c.eq(d.wait_exit(60), 0, "exit 0 after the drain")
    finally:
        d.stop()
        d.check_logs(c)


def group_refuse(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1"])
    try:
        c.ok(d.wait_ready(), "ready")
        fourier = {"method": "fourier", "intervals": 100}
        cases = [
            (dict(SMALL, horizon_s=4.9e-324), "/horizon_s"),
            (dict(SMALL, horizon_s=1e-4), "/horizon_s"),
            (dict(SMALL, horizon_s=0.01, discretization={"intervals": 20000}),
             "/discretization/intervals"),
            (dict(SMALL, discretization=dict(fourier, omega0_rad_s=1e308)),
             "/discretization/omega0_rad_s"),
            (dict(SMALL, discretization=dict(fourier, omega0_rad_s=100)),
             "/discretization/omega0_rad_s"),
            (dict(SMALL, initial_state={"kind": "rest", "ramp_s": 1e-300}),
             "/initial_state/ramp_s"),
            # issue #18, finding 3: a 375-byte request asking for a 37 MiB result
            (dict(SMALL, horizon_s=3600, output={"sample_interval_s": 0.036}),
             "/output/sample_interval_s"),
        ]
        for body, pointer in cases:
            r = d.post("/v1/jobs", body)
            doc = check_problem(c, s, r, 422, f"{pointer} {json.dumps(body)[-90:]}")
            ptrs = [e.get("pointer") for e in doc.get("errors", [])]
            c.ok(pointer in ptrs, f"{pointer}: pointer in {ptrs} ({doc.get('errors')})")
        c.eq(d.metrics().get("myoshare_jobs_submitted_total"), 0.0, "nothing accepted")
        # just inside the bounds: accepted and solved
        for body in (dict(SMALL, horizon_s=0.05, discretization={"intervals": 50}),
                     dict(SMALL, discretization=dict(fourier, omega0_rad_s=0.5))):
            jid = d.submit(body)
            doc = d.wait_final(jid)
            c.eq(doc and doc["status"], "succeeded", f"inside the bounds: {json.dumps(body)}")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)
    # the cap is the operator's: raised, the big result is accepted
    d = Daemon(exe, ["--workers", "1", "--max-output-values", "400000"])
    try:
        c.ok(d.wait_ready(), "ready (cap raised)")
        r = d.post("/v1/jobs", dict(SMALL, horizon_s=3600, output={"sample_interval_s": 0.036},
                                    solver={"time_limit_s": 1}))
        c.eq(r.status, 202, "--max-output-values 400000: 300003 values accepted")
        if r.status == 202:
            d.request("DELETE", f"/v1/jobs/{r.json()['id']}")
    finally:
        c.eq(d.stop(), 0, "exit status (cap raised)")
        d.check_logs(c)


def group_exports(c, exe, cli, root, s):
    from export_check import check_csv, check_schedule, check_sto
    tmp = mkdtemp("myoshare-exports-")
    tokens = os.path.join(tmp, "tokens")
    ta, tb = "exports-a-5b1e9c3d7f20", "exports-b-8e6d4c2a0f13"
    with open(tokens, "w") as f:
        f.write(f"{ta}\n{tb}\n")
    os.chmod(tokens, 0o600)
    A = {"Authorization": f"Bearer {ta}"}
    B = {"Authorization": f"Bearer {tb}"}
    with open(os.path.join(root, "api", "examples", "fes-schedule.json")) as f:
        req = json.load(f)
    req["horizon_s"] = 2
    req["discretization"]["intervals"] = 20
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens, "--max-output-values", "4000"])
    try:
        c.ok(d.wait_ready_auth(ta), "ready")
        r = d.request("POST", "/v1/jobs", req, {**A, "Content-Type": "application/json"})
        c.eq(r.status, 202, "submit with stimulation channels")
        jid = r.json()["id"]
        doc = d.wait_final_auth(jid, ta)
        c.eq(doc["status"], "succeeded", "job succeeded")
        result = doc["result"]
        st = result.get("stimulation", {})
        c.eq([ch["muscle"] for ch in st.get("channels", [])], ["BIC", "BRA", "BRD"],
             "a schedule per channel")
        c.eq(len(st.get("time_s", [])), 41, "2 s at 20 Hz: 41 updates")
        path = f"/v1/jobs/{jid}/result"

        r = d.get(path, A)
        c.eq(r.status, 200, "result: 200")
        c.eq(r.header("Content-Type"), "application/json", "result: JSON by default")
        c.eq(r.json(), result, "result: the job's result document")
        c.eq(r.header("Content-Disposition"), None, "result: JSON inline")
        c.eq(r.header("Vary"), "Accept", "result: Vary")
        errs = s.errors(r.json(), "result.schema.json")
        c.ok(not errs, f"result: schema: {errs}")
        for accept in ("*/*", "application/*", "application/json, text/csv;q=0.9"):
            r = d.get(path, {**A, "Accept": accept})
            c.eq((r.status, r.header("Content-Type")), (200, "application/json"),
                 f"Accept: {accept}")

        cli_csv = subprocess.run([cli, "solve", "-", "--format", "csv"],
                                 input=json.dumps(req).encode(), capture_output=True,
                                 check=True).stdout
        csv_ct = "text/csv; charset=utf-8; header=present"
        for accept in ("text/csv", "text/*", "text/csv;q=0.5, application/json;q=0.4",
                       "application/json;q=0, text/csv"):
            r = d.get(path, {**A, "Accept": accept})
            c.eq((r.status, r.header("Content-Type")), (200, csv_ct), f"Accept: {accept}")
        c.eq(r.header("Content-Disposition"), f'attachment; filename="{jid}.csv"',
             "csv: Content-Disposition")
        try:
            c.eq(check_csv(result, r.body.decode()), 21, "csv: every row equals the JSON")
        except AssertionError as e:
            c.ok(False, f"csv: {e}")
        c.ok(r.body == cli_csv, "csv: the same bytes as myoshare solve --format csv")

        sto_ct = "application/vnd.opensim.sto"
        r = d.get(path, {**A, "Accept": "text/csv;q=0.5, application/vnd.opensim.sto"})
        c.eq((r.status, r.header("Content-Type")), (200, sto_ct), "Accept: sto preferred")
        c.eq(r.header("Content-Disposition"), f'attachment; filename="{jid}.sto"',
             "sto: Content-Disposition")
        try:
            c.eq(check_sto(result, r.body.decode()), 21, "sto: every row equals the JSON")
        except AssertionError as e:
            c.ok(False, f"sto: {e}")

        # the query overrides Accept (download links)
        r = d.get(path + "?format=csv", {**A, "Accept": "application/json"})
        c.eq((r.status, r.header("Content-Type")), (200, csv_ct), "?format=csv over Accept")
        r = d.get(path + "?format=sto", {**A, "Accept": "text/html"})
        c.eq((r.status, r.header("Content-Type")), (200, sto_ct), "?format=sto over Accept")
        r = d.get(path + "?format=json", A)
        c.eq((r.status, r.header("Content-Type")), (200, "application/json"), "?format=json")
        c.eq(r.header("Content-Disposition"), f'attachment; filename="{jid}.json"',
             "?format=json: a download")
        # the schedules, by ?format= only
        r = d.get(path + "?format=schedule", {**A, "Accept": "text/csv"})
        c.eq((r.status, r.header("Content-Type")), (200, csv_ct), "?format=schedule")
        c.eq(r.header("Content-Disposition"), f'attachment; filename="{jid}.schedule.csv"',
             "schedule: Content-Disposition")
        try:
            c.eq(check_schedule(result, r.body.decode()), 41, "schedule: every row equals the JSON")
        except AssertionError as e:
            c.ok(False, f"schedule: {e}")
        cli_sched = subprocess.run([cli, "solve", "-", "--format", "schedule"],
                                   input=json.dumps(req).encode(), capture_output=True,
                                   check=True).stdout
        c.ok(r.body == cli_sched, "schedule: the same bytes as myoshare solve --format schedule")
        r = d.request("POST", "/v1/jobs", SMALL, A)
        c.eq(r.status, 202, "submit a job without channels")
        plain = r.json()["id"]
        c.eq((d.wait_final_auth(plain, ta) or {}).get("status"), "succeeded", "it succeeds")
        r = d.get(f"/v1/jobs/{plain}/result?format=schedule", A)
        doc = check_problem(c, s, r, 409, "the schedule of a job without channels")
        c.ok("no stimulation" in doc.get("detail", ""), f"409 says why: {doc}")
        r = d.get(f"/v1/jobs/{plain}/result", {**A, "Accept": "text/csv"})
        c.eq(r.status, 200, "its CSV")
        c.ok("stimulation" not in d.get(f"/v1/jobs/{plain}/result", A).json(),
             "no stimulation member without channels")
        r = d.request("HEAD", path, headers={**A, "Accept": "text/csv"})
        c.eq((r.status, r.header("Content-Type"), r.body), (200, csv_ct, b""), "HEAD result")

        # refusals
        for accept in ("text/html", "application/json;q=0", "image/*, text/plain"):
            r = d.get(path, {**A, "Accept": accept})
            check_problem(c, s, r, 406, f"Accept: {accept}")
        r = d.get(path + "?format=xlsx", A)
        check_problem(c, s, r, 400, "?format=xlsx")
        r = d.get(path, B)
        p404 = check_problem(c, s, r, 404, "another token's job")
        r = d.get(f"/v1/jobs/{'0' * 32}/result", A)
        c.eq(check_problem(c, s, r, 404, "unknown job").get("detail"), p404.get("detail"),
             "a foreign job is answered like an unknown one")
        r = d.request("DELETE", path, headers=A)
        check_problem(c, s, r, 405, "DELETE result")
        c.eq(r.header("Allow"), "GET, HEAD", "DELETE result: Allow")

        # no result yet: a queued job behind a long one, and one cancelled before it ran
        r = d.request("POST", "/v1/jobs", LONG, A)
        c.eq(r.status, 202, f"submit a long job: {r.body[:200]!r}")
        long_id = r.json()["id"]
        r = d.request("POST", "/v1/jobs", SMALL, A)
        c.eq(r.status, 202, "submit a job behind it")
        q_id = r.json()["id"]
        r = d.get(f"/v1/jobs/{q_id}/result", A)
        state = d.job_auth(q_id, ta)["status"]
        if r.status == 409:
            check_problem(c, s, r, 409, "a queued job's result")
        else:
            c.eq(state, "succeeded", f"result {r.status} of a job that is {state}")
        r = d.request("DELETE", f"/v1/jobs/{q_id}", headers=A)
        doc = d.wait_final_auth(q_id, ta)
        if doc["status"] == "cancelled" and doc.get("result") is None:
            r = d.get(f"/v1/jobs/{q_id}/result", A)
            doc409 = check_problem(c, s, r, 409, "a cancelled job's result")
            c.ok("cancelled" in doc409.get("detail", ""), f"409 says why: {doc409}")
        d.request("DELETE", f"/v1/jobs/{long_id}", headers=A)
        d.wait_final_auth(long_id, ta)

        # the updates count towards --max-output-values: 21 samples x 3 + 41 x 3 fits 4000,
        # at 1000 Hz (2001 updates x 3 channels) it does not
        big = dict(req, output={"stimulation_rate_hz": 1000})
        r = d.request("POST", "/v1/jobs", big, A)
        doc = check_problem(c, s, r, 422, "a rate past --max-output-values")
        c.ok(any(e["pointer"] == "/output/stimulation_rate_hz" for e in doc.get("errors", [])),
             f"422 names /output/stimulation_rate_hz: {doc}")
        bad = json.loads(json.dumps(req))
        bad["muscles"][1]["stimulation"]["pulse_width_us"] = {"threshold": 400, "saturation": 100}
        r = d.request("POST", "/v1/jobs", bad, A)
        doc = check_problem(c, s, r, 422, "saturation below threshold")
        c.ok(any(e["pointer"] == "/muscles/1/stimulation/pulse_width_us/saturation"
                 for e in doc.get("errors", [])), f"422 names the saturation: {doc}")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


GROUPS = {"api": group_api, "stream": group_stream, "errors": group_errors,
          "equivalence": group_equivalence, "concurrency": group_concurrency,
          "faults": group_faults, "drain": group_drain, "retry": group_retry,
          "refuse": group_refuse, "exports": group_exports}

if __name__ == "__main__":
    sys.exit(main(GROUPS, sys.argv))
