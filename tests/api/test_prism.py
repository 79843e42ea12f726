#!/usr/bin/python3
"""tests/api/test_prism.py — api/openapi.yaml against the real daemon, checked by Stoplight Prism
(suite 'schema').

usage: test_prism.py prism MYOSHARED MYOSHARE SOURCE_ROOT

@stoplight/prism-cli 5.16.0 (deploy/install-deps.sh installs it into SOURCE_ROOT/tools from the
npm registry; exit 77 when it is not there) runs as a validating proxy, `prism proxy --errors`
on port 0 of 127.0.0.1, in front of three daemons on 127.0.0.1 port 0: one open (no tokens),
one with --auth-tokens, one with a rate limit that refuses all but its first request. Every
operation of the description is sent through Prism with its success and its documented errors
(the request bodies are the description's own examples), and Prism checks each request against
the description and each answer against the declared statuses, media types, headers and
schemas. Any violation it reports fails the test: an sl-violations header (every violation,
warnings included: an undeclared 4xx is only a warning to Prism), an answer of Prism's own (its
problem types; under --errors a violation becomes a 500 of Prism's), or an error or warning
line in its log.

Requests that break the description on purpose (a text/plain body for the 415, an invalid job
for the 422, a bad ?after= for the 400) go through a second proxy with --validate-request=false:
under --errors Prism answers an invalid request itself and never forwards it
(stoplightio/prism#1694), so there only the daemon's answer is validated.

What Prism does not check, the test checks against the same description itself:
  - NDJSON and SSE bodies (Prism buffers a stream and takes it as one string): every line, and
    every SSE event's data, against service.schema.json (#/$defs/event, #/$defs/heartbeat);
  - HEAD answers: Prism 5.16.0 parses the absent body of a HEAD answer with a JSON Content-Type
    and fails ("invalid json response body ... Unexpected end of JSON input"), so HEAD goes to
    the daemon directly: a declared status, no body, the GET's Content-Type;
  - what Prism cannot forward as sent: a body that says JSON but is not (Prism parses it first)
    and a body without Content-Length (Prism sends one): sent directly, checked for a declared
    status, media type and schema.
Every status declared for every operation is exercised but 500 (out of memory only).
Prism connects to nothing but 127.0.0.1: it has no telemetry, and every $ref of the description
is a local file (checked with `strace -f -e trace=connect` when this test was written).
"""
import http.client
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from service_lib import (LONG, SLOW, SMALL, Daemon, Response, main, mkdtemp,  # noqa: E402
                         parse_sse)

PRISM_VERSION = "5.16.0"
FINAL = ("result", "failed", "cancelled")
ALICE, BOB = "alice-0123456789abcdef", "bob-fedcba9876543210"
SCRAPER = "scraper-00112233445566778899"  # the --metrics-token of the auth daemon
UNKNOWN = "0123456789abcdef0123456789abcdef"  # a well-formed id that no job has
# a solve of a minute (it reaches its time limit): it keeps the one worker busy while the queue
# is full and while the daemon drains, however fast the machine; cancelled or cut by --grace-s
BUSY = dict(LONG, discretization={"intervals": 6000})
JOBS, SOLVE, JOB, EVENTS = "/v1/jobs", "/v1/solve", "/v1/jobs/{id}", "/v1/jobs/{id}/events"
RESULT = "/v1/jobs/{id}/result"
SWEEPS = "/v1/sweeps"
SWEEP = {"base": SMALL, "variants": [{"/objective/kind": "activation"},
                                     {"/objective/kind": "fatigue"}]}


def body_for(path, request):
    """request as POST path takes it: a sweep of the one variant for /v1/sweeps."""
    return {"base": request, "variants": [{}]} if path == SWEEPS else request
STO = "application/vnd.opensim.sto"


def bearer(token):
    return {"Authorization": f"Bearer {token}"}


def base_type(ctype):
    return (ctype or "").split(";")[0].strip().lower()


class Contract:
    """api/openapi.yaml, and which of its declared answers the test has seen."""

    def __init__(self, path):
        import yaml  # Debian's python3-yaml (deploy/install-deps.sh)
        with open(path, encoding="utf-8") as f:
            self.spec = yaml.safe_load(f)
        self.seen = set()

    def operations(self):
        """(method, path template, operation) for every operation, in the file's order."""
        for template, item in self.spec["paths"].items():
            for method, op in item.items():
                if method in ("get", "put", "post", "delete", "options", "head", "patch",
                              "trace"):
                    yield method, template, op

    def declared(self):
        return {(m, t, str(code)) for m, t, op in self.operations() for code in op["responses"]}

    def _deref(self, node, kind):
        while "$ref" in node and node["$ref"].startswith(f"#/components/{kind}/"):
            node = self.spec["components"][kind][node["$ref"].split("/")[-1]]
        return node

    def response(self, method, template, status):
        op = self.spec["paths"][template].get(method.lower())
        r = op and op["responses"].get(str(status))
        return None if r is None else self._deref(r, "responses")

    def headers(self, response):
        return {name: self._deref(h, "headers") for name, h in response.get("headers", {}).items()}

    def schema_target(self, schema):
        """(schema file, $defs name or None) of a media type's schema, None if inline."""
        schema = self._deref(schema, "schemas")
        ref = schema.get("$ref")
        if ref is None:
            return None
        file, _, frag = ref.partition("#")
        return os.path.basename(file), (frag.split("/")[-1] if frag else None)

    def allowed(self, template):
        """The methods the description gives a path (but the not-allowed ones), as Allow says."""
        return {m.upper() for m, t, op in self.operations()
                if t == template and "not-allowed" not in op.get("tags", [])}


class Prism:
    """`prism proxy --errors` on 127.0.0.1 port 0 in front of the daemon on upstream_port."""

    def __init__(self, exe, spec, upstream_port, name, validate_request=True):
        self.name = name
        self.log_path = os.path.join(mkdtemp("myoshare-prism-"), "prism.log")
        self.log = open(self.log_path, "wb")
        cmd = [exe, "proxy", "--errors", "--host", "127.0.0.1", "--port", "0", spec,
               f"http://127.0.0.1:{upstream_port}"]
        if not validate_request:
            cmd.append("--validate-request=false")
        env = dict(os.environ, FORCE_COLOR="0", NO_COLOR="1")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self.log,
                                     stderr=subprocess.STDOUT, env=env)
        self.port = None
        self.sent = 0

    def wait(self, timeout=60):
        deadline = time.monotonic() + timeout * SLOW
        while time.monotonic() < deadline and self.proc.poll() is None:
            m = re.search(r"Prism is listening on http://127\.0\.0\.1:(\d+)", self.text())
            if m:
                self.port = int(m.group(1))
                return True
            time.sleep(0.05)
        return False

    def text(self):
        if not self.log.closed:
            self.log.flush()
        with open(self.log_path, "rb") as f:
            return re.sub(r"\x1b\[[0-9;]*m", "", f.read().decode("utf-8", "replace"))

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()

    def problems(self):
        """Log lines of a violation, an error or a warning."""
        return [line for line in self.text().splitlines()
                if "Violation" in line or re.search(r"[✖⚠]\s+(error|warn|fatal)", line)]


def exchange(port, method, path, body=None, headers=None, timeout=120):
    h = dict(headers or {})
    if isinstance(body, (dict, list)):
        body = json.dumps(body)
        h.setdefault("Content-Type", "application/json")
    if isinstance(body, str):
        body = body.encode()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout * SLOW)
    try:
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        return Response(r.status, r.getheaders(), r.read())
    finally:
        c.close()


def raw_exchange(port, data, timeout=30):
    """Sends raw bytes on a connection the server closes; the one response, parsed."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout * SLOW) as k:
        k.sendall(data)
        buf = b""
        while True:
            chunk = k.recv(65536)
            if not chunk:
                break
            buf += chunk
    head, _, body = buf.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    parts = lines[0].split()
    headers = [tuple(x.strip() for x in line.split(":", 1)) for line in lines[1:] if ":" in line]
    return Response(int(parts[1]) if len(parts) > 1 else 0, headers, body)


class Run:
    """The checks of one run: through Prism, or straight to a daemon against the contract."""

    def __init__(self, c, schemas, contract):
        self.c, self.s, self.contract = c, schemas, contract
        self.direct_count = 0

    def via(self, prism, method, template, path, status, body=None, headers=None, what=None):
        what = f"{prism.name}: {what or method + ' ' + path}"
        try:
            r = exchange(prism.port, method, path, body, headers)
        except OSError as e:
            self.c.ok(False, f"{what}: {e!r}")
            return Response(0, [], b"")
        prism.sent += 1
        violations = r.header("sl-violations")
        self.c.ok(violations is None, f"{what}: Prism reports {violations}")
        ptype = ""
        if base_type(r.header("Content-Type")) == "application/problem+json":
            try:
                ptype = str(r.json().get("type", ""))
            except (ValueError, AttributeError):
                pass
        own = ptype.startswith("https://stoplight.io/prism/")
        self.c.ok(not own, f"{what}: an answer of Prism's own: {r.status} {r.body[:600]!r}")
        self.c.eq(r.status, status, f"{what}: status")
        if not own and violations is None:
            self.contract.seen.add((method.lower(), template, str(r.status)))
        return r

    def direct(self, daemon, method, template, path, status, body=None, headers=None, raw=None,
               what=None, get_type=None):
        """Straight to the daemon; the answer is checked against the description here."""
        what = f"direct: {what or method + ' ' + path}"
        self.direct_count += 1
        if raw is not None:
            r = raw_exchange(daemon.port, raw)
        else:
            r = exchange(daemon.port, method, path, body, headers)
        c = self.c
        c.eq(r.status, status, f"{what}: status")
        resp = self.contract.response(method, template, r.status)
        declared = resp is not None
        if not c.ok(declared, f"{what}: {r.status} is not declared for {method} {template}"):
            return r
        for name, h in self.contract.headers(resp).items():
            if h.get("required") or name in ("WWW-Authenticate", "Allow"):
                c.ok(r.header(name) is not None, f"{what}: no {name} header")
        if method == "HEAD":
            c.eq(r.body, b"", f"{what}: HEAD has no body")
            want = get_type or ("application/problem+json" if r.status >= 400 else None)
            if want is not None:
                c.eq(base_type(r.header("Content-Type")), want, f"{what}: the GET's Content-Type")
        else:
            content = resp.get("content", {})
            ctype = base_type(r.header("Content-Type"))
            if c.ok(ctype in content, f"{what}: media type {ctype} is not declared: "
                    f"{sorted(content)}") and ctype.endswith("json"):
                target = self.contract.schema_target(content[ctype].get("schema", {}))
                try:
                    doc = json.loads(r.body)
                except ValueError:
                    doc = None
                    c.ok(False, f"{what}: not JSON: {r.body[:200]!r}")
                if target is not None and doc is not None:
                    errs = self.s.errors(doc, *target)
                    c.ok(not errs, f"{what}: fails {target[0]} {target[1] or ''}: {errs[:3]}")
        self.contract.seen.add((method.lower(), template, str(r.status)))
        return r

    # ---- the streams, which Prism does not look into ----
    def ndjson(self, r, what, whole=True):
        c = self.c
        c.eq(base_type(r.header("Content-Type")), "application/x-ndjson", f"{what}: media type")
        events = []
        for i, line in enumerate(r.body.decode("utf-8", "replace").split("\n")):
            if line == "":
                continue
            try:
                obj = json.loads(line)
            except ValueError:
                c.ok(False, f"{what}: line {i} is not JSON: {line[:200]!r}")
                continue
            kind = "heartbeat" if isinstance(obj, dict) and obj.get("type") == "heartbeat" \
                else "event"
            errs = self.s.errors(obj, "service.schema.json", kind)
            c.ok(not errs, f"{what}: line {i} fails service.schema.json#/$defs/{kind}: {errs[:3]}")
            if kind == "event" and isinstance(obj, dict):
                events.append(obj)
        self.log_order(events, what, whole)
        return events

    def sse(self, r, what, whole=True):
        c = self.c
        c.eq(base_type(r.header("Content-Type")), "text/event-stream", f"{what}: media type")
        text = r.body.decode("utf-8", "replace")
        odd = [line for line in text.split("\n")
               if line and not line.startswith(("id: ", "event: ", "data: ", ":"))]
        c.ok(not odd, f"{what}: lines that are no SSE field or comment: {odd[:3]}")
        blocks, _ = parse_sse(text)
        events = []
        for ev_id, name, data in blocks:
            errs = self.s.errors(data, "service.schema.json", "event")
            c.ok(not errs, f"{what}: event {ev_id} fails service.schema.json#/$defs/event: "
                 f"{errs[:3]}")
            c.ok(isinstance(data, dict) and ev_id == str(data.get("seq")) and
                 name == data.get("type"), f"{what}: id/event lines {ev_id}/{name} vs {data}")
            events.append(data)
        self.log_order(events, what, whole)
        return events

    def log_order(self, events, what, whole):
        seqs = [e.get("seq", 0) for e in events]
        self.c.ok(all(a < b for a, b in zip(seqs, seqs[1:])), f"{what}: seq increasing {seqs}")
        if whole:
            self.c.ok(events and events[0].get("type") == "queued" and
                      events[-1].get("type") in FINAL, f"{what}: queued first, final last: "
                      f"{[e.get('type') for e in events][:3]}...")


def fill(template, job):
    return template.replace("{id}", job)


# ------------------------------------------------------------------ the open daemon
def open_daemon(run, d, strict, lax, examples):
    via, direct, c = run.via, run.direct, run.c
    for path in ("/livez", "/readyz", "/v1/presets", "/metrics"):
        via(strict, "GET", path, path, 200)

    # the description's request examples, as an example-driven client sends them
    ids = {}
    for name, ex in examples.items():
        r = via(strict, "POST", JOBS, JOBS, 202, body=ex["value"], what=f"POST {JOBS} ({name})")
        if r.status == 202:
            ids[name] = r.json()["id"]
            c.eq(r.header("Location"), f"/v1/jobs/{ids[name]}", f"example {name}: Location")
            c.eq((d.wait_final(ids[name]) or {}).get("status"), "succeeded",
                 f"example {name} succeeded")
    if not c.ok("quick" in ids, "no job to go on with: the open daemon's other checks skipped"):
        return
    job = ids["quick"]

    via(strict, "GET", JOB, fill(JOB, job), 200)
    # the caller's jobs (issue #20): the examples' among them, newest first
    r = via(strict, "GET", JOBS, JOBS, 200, what="GET /v1/jobs")
    listed = [j["id"] for j in r.json().get("jobs", [])] if r.status == 200 else []
    c.ok(set(ids.values()) <= set(listed), "GET /v1/jobs lists the jobs submitted")
    r = via(strict, "GET", JOBS, JOBS + "?limit=1", 200, what="GET /v1/jobs?limit=1")
    c.eq(len(r.json().get("jobs", [])) if r.status == 200 else None, 1, "?limit=1: one job")
    via(lax, "GET", JOBS, JOBS + "?limit=0", 400, what="GET /v1/jobs?limit=0")
    events = run.ndjson(via(strict, "GET", EVENTS, fill(EVENTS, job), 200), "events NDJSON")
    sse = run.sse(via(strict, "GET", EVENTS, fill(EVENTS, job), 200,
                      headers={"Accept": "text/event-stream"}, what="events SSE"), "events SSE")
    c.eq(sse, events, "SSE and NDJSON carry the same events")
    n = events[1]["seq"] if len(events) > 2 else 1
    rest = run.ndjson(via(strict, "GET", EVENTS, fill(EVENTS, job) + f"?after={n}", 200),
                      "events ?after=", whole=False)
    c.eq(rest, [e for e in events if e["seq"] > n], "?after= resumes")
    last = str(events[-1]["seq"]) if events else "1"
    via(strict, "GET", EVENTS, fill(EVENTS, job), 204,
        headers={"Accept": "text/event-stream", "Last-Event-ID": last}, what="SSE past the end")
    via(lax, "GET", EVENTS, fill(EVENTS, job) + "?after=x", 400)
    via(lax, "GET", EVENTS, fill(EVENTS, job), 400, headers={"Last-Event-ID": "y"},
        what="events, Last-Event-ID: y")

    # the result alone: JSON, CSV, .sto by Accept and ?format= (issue #17); 406, 400, 404
    via(strict, "GET", RESULT, fill(RESULT, job), 200, what="result, JSON")
    for accept in ("text/csv", STO):
        r = via(strict, "GET", RESULT, fill(RESULT, job), 200, headers={"Accept": accept},
                what=f"result, Accept: {accept}")
        c.eq(base_type(r.header("Content-Type")), accept, f"result as {accept}")
    via(strict, "GET", RESULT, fill(RESULT, job) + "?format=csv", 200, what="result ?format=csv")
    via(strict, "GET", RESULT, fill(RESULT, job) + "?format=schedule", 409,
        what="the schedules of a result without channels")
    via(lax, "GET", RESULT, fill(RESULT, job), 406, headers={"Accept": "text/html"},
        what="result, Accept: text/html")
    via(lax, "GET", RESULT, fill(RESULT, job) + "?format=xlsx", 400)
    via(strict, "GET", RESULT, fill(RESULT, UNKNOWN), 404)
    direct(d, "HEAD", RESULT, fill(RESULT, job), 200, get_type="application/json")
    direct(d, "HEAD", RESULT, fill(RESULT, job), 200, headers={"Accept": "text/csv"},
           get_type="text/csv", what="HEAD result, CSV")
    direct(d, "HEAD", RESULT, fill(RESULT, job) + "?format=xlsx", 400)
    direct(d, "HEAD", RESULT, fill(RESULT, job), 406, headers={"Accept": "text/html"},
           what="HEAD result, Accept: text/html")
    direct(d, "HEAD", RESULT, fill(RESULT, UNKNOWN), 404)

    # HEAD: straight to the daemon (Prism cannot take a HEAD answer of a JSON type)
    direct(d, "HEAD", JOB, fill(JOB, job), 200, get_type="application/json")
    direct(d, "HEAD", JOB, fill(JOB, UNKNOWN), 404)
    direct(d, "HEAD", EVENTS, fill(EVENTS, job), 200, get_type="application/x-ndjson")
    direct(d, "HEAD", EVENTS, fill(EVENTS, job), 200, headers={"Accept": "text/event-stream"},
           get_type="text/event-stream", what="HEAD events, SSE")
    direct(d, "HEAD", EVENTS, fill(EVENTS, job) + "?after=x", 400)
    direct(d, "HEAD", EVENTS, fill(EVENTS, UNKNOWN), 404)
    direct(d, "HEAD", JOBS, JOBS, 200, get_type="application/json")
    for path, ctype in (("/v1/presets", "application/json"), ("/livez", "application/json"),
                        ("/readyz", "application/json"), ("/metrics", "text/plain")):
        direct(d, "HEAD", path, path, 200, get_type=ctype)

    # 404: no such job; 405: every method declared not-allowed, with the Allow it declares
    via(strict, "GET", JOB, fill(JOB, UNKNOWN), 404)
    via(strict, "DELETE", JOB, fill(JOB, UNKNOWN), 404)
    via(strict, "GET", EVENTS, fill(EVENTS, UNKNOWN), 404)
    for method, template, op in run.contract.operations():
        if "not-allowed" in op.get("tags", []):
            r = via(strict, method.upper(), template, fill(template, job), 405)
            c.eq(set((r.header("Allow") or "").split(", ")), run.contract.allowed(template),
                 f"{method.upper()} {template}: Allow is what the description gives the path")
    via(strict, "DELETE", JOB, fill(JOB, job), 409, what="DELETE of a succeeded job")

    # Idempotency-Key: a replay is 200 with the first Location; the key with another body 422
    key = {"Idempotency-Key": "prism-test-0001"}
    r1 = via(strict, "POST", JOBS, JOBS, 202, body=SMALL, headers=key, what="submit with a key")
    r2 = via(strict, "POST", JOBS, JOBS, 200, body=SMALL, headers=key, what="the same again")
    c.eq(r2.header("Location"), r1.header("Location"), "the replay names the first job")
    via(strict, "POST", JOBS, JOBS, 422, body=dict(SMALL, horizon_s=6), headers=key,
        what="the key with another request")
    via(lax, "POST", JOBS, JOBS, 400, body=SMALL, headers={"Idempotency-Key": "k" * 256},
        what="a key of 256 characters")
    if r1.status == 202:
        d.wait_final(r1.json()["id"])

    # a sweep (issue #19): its job, its summary as JSON and CSV; a bad variant; the limit
    skey = {"Idempotency-Key": "prism-sweep-0001"}
    r = via(strict, "POST", SWEEPS, SWEEPS, 202, body=SWEEP, headers=skey, what="POST /v1/sweeps")
    via(strict, "POST", SWEEPS, SWEEPS, 200, body=SWEEP, headers=skey, what="a sweep replayed")
    if r.status == 202:
        sid = r.json()["id"]
        d.wait_final(sid)
        via(strict, "GET", JOB, fill(JOB, sid), 200, what="the sweep's job")
        via(strict, "GET", RESULT, fill(RESULT, sid), 200, what="the sweep's summary")
        via(strict, "GET", RESULT, fill(RESULT, sid), 200, headers={"Accept": "text/csv"},
            what="the sweep's summary as CSV")
        via(strict, "GET", EVENTS, fill(EVENTS, sid), 200, what="the sweep's events")
    via(strict, "POST", SWEEPS, SWEEPS, 422,
        body=dict(SWEEP, variants=[{"/horizon_s": 5}, {"/horizon_s": -1}]), what="a bad variant")
    via(strict, "POST", SWEEPS, SWEEPS, 413,
        body=dict(SWEEP, variants=[{"/horizon_s": 5 + i} for i in range(101)]),
        what="more variants than --max-variants")

    # bodies the daemon refuses before reading them: 415, 413; then 422
    for path, ctype, body in ((JOBS, "text/plain", json.dumps(SMALL)),
                              (SWEEPS, "text/plain", json.dumps(SWEEP)),
                              (SOLVE, "application/xml", "<job/>"),
                              (JOBS, "application/x-www-form-urlencoded", "horizon_s=5")):
        r = via(lax, "POST", path, path, 415, body=body, headers={"Content-Type": ctype},
                what=f"POST {path} as {ctype}")
        c.eq(r.header("Accept-Post"), "application/json", f"POST {path} as {ctype}: Accept-Post")
    big = dict(SMALL, pad="x" * 9000)  # over --max-body-bytes 8192
    for path in (JOBS, SOLVE):
        via(lax, "POST", path, path, 413, body=big, what=f"POST {path}, 9 kB")
        via(lax, "POST", path, path, 422, body=dict(SMALL, preset="nope"),
            what=f"POST {path}, an unknown preset")

    # POST /v1/solve streams (NDJSON, SSE), with a Location
    quick = examples["quick"]["value"]
    r = via(strict, "POST", SOLVE, SOLVE, 200, body=quick, what="solve NDJSON")
    got = run.ndjson(r, "solve NDJSON")
    c.ok(got and r.header("Location") == f"/v1/jobs/{got[0].get('job')}", "solve: Location")
    run.sse(via(strict, "POST", SOLVE, SOLVE, 200, body=quick,
                headers={"Accept": "text/event-stream"}, what="solve SSE"), "solve SSE")

    # what Prism cannot forward as sent: malformed JSON (it parses it), no Content-Length
    for path in (JOBS, SOLVE, SWEEPS):
        direct(d, "POST", path, path, 400, body='{"preset": "elbow-flexors",',
               headers={"Content-Type": "application/json"}, what=f"POST {path}, cut JSON")
        direct(d, "POST", path, path, 411,
               raw=f"POST {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n".encode(),
               what=f"POST {path} without Content-Length")

    # a full queue (1 worker busy, 1 queued): 503 with Retry-After; cancel queued and running
    running = d.submit(BUSY)
    c.eq((d.wait_status(running, ("running",)) or {}).get("status"), "running", "long job runs")
    # initial_state after_job: a job that is not there is 404, one without a final state 409
    for path in (JOBS, SOLVE, SWEEPS):
        for jid, status in ((UNKNOWN, 404), (running, 409)):
            via(strict, "POST", path, path, status,
                body=body_for(path, dict(SMALL, initial_state={"kind": "after_job", "job": jid})),
                what=f"POST {path}, after_job of a {'missing' if status == 404 else 'running'} job")
    # a running job has no result yet
    via(strict, "GET", RESULT, fill(RESULT, running), 409, what="the result of a running job")
    direct(d, "HEAD", RESULT, fill(RESULT, running), 409, what="HEAD result of a running job")
    queued = d.submit(SMALL)
    via(strict, "GET", JOB, fill(JOB, running), 200, what="a running job")
    for path in (JOBS, SOLVE, SWEEPS):
        r = via(strict, "POST", path, path, 503, body=body_for(path, SMALL),
                what=f"POST {path}, queue full")
        ra = r.header("Retry-After") or ""
        c.ok(ra.isdigit() and int(ra) >= 1, f"POST {path}, queue full: Retry-After {ra!r}")
    via(strict, "DELETE", JOB, fill(JOB, queued), 200, what="cancel a queued job")
    r = via(strict, "DELETE", JOB, fill(JOB, running), 202, what="cancel a running job")
    c.eq((d.wait_final(running) or {}).get("status"), "cancelled", "the running job is cancelled")
    via(strict, "DELETE", JOB, fill(JOB, running), 200, what="cancel a cancelled job")


def drain(run, d, strict):
    """SIGTERM with a job solving (BUSY; --grace-s 2 then stops its worker): /readyz and
    submissions are 503 meanwhile."""
    running = d.submit(BUSY)
    run.c.ok(d.wait_for(lambda: (d.job(running) or {}).get("iterations", 0) > 0, 60),
             "the job for the drain is solving")
    d.signal(signal.SIGTERM)
    run.c.ok(d.wait_for(lambda: d.get("/readyz").status == 503, 10), "draining")
    run.via(strict, "GET", "/readyz", "/readyz", 503, what="GET /readyz, draining")
    run.direct(d, "HEAD", "/readyz", "/readyz", 503, what="HEAD /readyz, draining")
    for path in (JOBS, SOLVE):
        run.via(strict, "POST", path, path, 503, body=SMALL, what=f"POST {path}, draining")


# ------------------------------------------------------------------ tokens
def auth_daemon(run, d, strict):
    via, c = run.via, run.c
    c.ok(d.wait_ready_auth(ALICE), "auth daemon ready")
    r = via(strict, "POST", JOBS, JOBS, 202, body=SMALL, headers=bearer(ALICE),
            what="alice submits")
    if r.status != 202:
        return
    job = r.json()["id"]
    c.eq((d.wait_final_auth(job, ALICE) or {}).get("status"), "succeeded", "alice's job")
    via(strict, "GET", JOB, fill(JOB, job), 200, headers=bearer(ALICE), what="alice reads it")
    run.ndjson(via(strict, "GET", EVENTS, fill(EVENTS, job), 200, headers=bearer(ALICE),
                   what="alice streams it"), "alice's events")
    for method, template in (("GET", JOB), ("DELETE", JOB), ("GET", EVENTS), ("GET", RESULT)):
        via(strict, method, template, fill(template, job), 404, headers=bearer(BOB),
            what=f"bob: {method} {template} of alice's job")
    via(strict, "GET", "/livez", "/livez", 200, what="/livez without a token")
    # /metrics: the metrics token alone (issue #18); a client's token is 403
    via(strict, "GET", "/metrics", "/metrics", 200, headers=bearer(SCRAPER),
        what="/metrics with the metrics token")
    via(strict, "GET", "/metrics", "/metrics", 403, headers=bearer(ALICE),
        what="/metrics with a client's token")
    run.direct(d, "HEAD", "/metrics", "/metrics", 403, headers=bearer(ALICE),
               what="HEAD /metrics with a client's token")
    # 401 on every operation but /livez's, without a token and with one the daemon does not know
    for method, template, op in run.contract.operations():
        if template == "/livez":
            continue
        path = fill(template, job)
        body = (SMALL if method == "post" and template in (JOBS, SOLVE) else
                SWEEP if method == "post" and template == SWEEPS else None)
        for headers, challenge in (({}, 'Bearer realm="myoshare"'),
                                   (bearer("not-a-token"),
                                    'Bearer realm="myoshare", error="invalid_token"')):
            what = f"{method.upper()} {template}, {'a wrong' if headers else 'no'} token"
            if method == "head":
                r = run.direct(d, "HEAD", template, path, 401, headers=headers, what=what)
            else:
                r = via(strict, method.upper(), template, path, 401, body=body, headers=headers,
                        what=what)
            c.eq(r.header("WWW-Authenticate"), challenge, f"{what}: challenge")


# ------------------------------------------------------------------ the rate limit
def rate_daemon(run, d, strict):
    """--rate-limit 0.001 --rate-burst 1: the first request is taken, every later one 429."""
    run.via(strict, "GET", "/livez", "/livez", 200, what="/livez, not rate limited")
    run.via(strict, "GET", "/v1/presets", "/v1/presets", 200, what="the one request of the burst")
    for method, template, op in run.contract.operations():
        if template == "/livez":
            continue
        path = fill(template, UNKNOWN)
        body = (SMALL if method == "post" and template in (JOBS, SOLVE) else
                SWEEP if method == "post" and template == SWEEPS else None)
        what = f"{method.upper()} {template} beyond the rate"
        if method == "head":
            r = run.direct(d, "HEAD", template, path, 429, what=what)
        else:
            r = run.via(strict, method.upper(), template, path, 429, body=body, what=what)
        ra = r.header("Retry-After") or ""
        run.c.ok(ra.isdigit() and int(ra) >= 1, f"{what}: Retry-After {ra!r}")


def group_prism(c, exe, cli, root, s):
    prism_exe = os.path.join(root, "tools", "node_modules", ".bin", "prism")
    spec = os.path.join(root, "api", "openapi.yaml")
    contract = Contract(spec)
    run = Run(c, s, contract)
    examples = contract.spec["components"]["requestBodies"]["Job"]["content"][
        "application/json"]["examples"]
    with open(os.path.join(root, "api", "examples", "paper-fatigue.json"), encoding="utf-8") as f:
        c.eq(examples["paper-fatigue"]["value"], json.load(f),
             "the paper-fatigue example of the description is api/examples/paper-fatigue.json")
    tmp = mkdtemp("myoshare-prism-")
    tokens = os.path.join(tmp, "tokens")
    with open(tokens, "w") as f:
        f.write(f"{ALICE}\n{BOB}\n")
    t0 = time.monotonic()
    daemons, proxies = [], []
    try:
        d_open = Daemon(exe, ["--workers", "1", "--queue-size", "1", "--max-body-bytes", "8192",
                              "--grace-s", "2"])
        daemons.append(d_open)
        scraper = os.path.join(tmp, "metrics-token")
        with open(scraper, "w") as f:
            f.write(f"{SCRAPER}\n")
        d_auth = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens,
                              "--metrics-token", scraper])
        daemons.append(d_auth)
        d_rate = Daemon(exe, ["--workers", "1", "--rate-limit", "0.001", "--rate-burst", "1"])
        daemons.append(d_rate)
        strict = Prism(prism_exe, spec, d_open.port, "prism")
        lax = Prism(prism_exe, spec, d_open.port, "prism --validate-request=false", False)
        strict_auth = Prism(prism_exe, spec, d_auth.port, "prism (tokens)")
        strict_rate = Prism(prism_exe, spec, d_rate.port, "prism (rate limit)")
        proxies = [strict, lax, strict_auth, strict_rate]
        for p in proxies:
            if not c.ok(p.wait(), f"{p.name} listens: {p.text()[-2000:]}"):
                return
        c.ok(d_open.wait_ready(), "open daemon ready")
        open_daemon(run, d_open, strict, lax, examples)
        # a head over --max-header-bytes: straight to the daemon (Node's own limit, 16 KiB,
        # is below the daemon's 32 KiB)
        for path in (JOBS, SOLVE, SWEEPS):
            big = json.dumps(body_for(path, SMALL)).encode()
            raw = (f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                   f"X-Pad: {'a' * 33000}\r\nContent-Length: {len(big)}\r\n\r\n").encode() + big
            run.direct(d_open, "POST", path, path, 431, raw=raw,
                       what=f"POST {path} with a 33 kB head")
        auth_daemon(run, d_auth, strict_auth)
        rate_daemon(run, d_rate, strict_rate)
        drain(run, d_open, strict)
    finally:
        for p in proxies:
            p.stop()
        for d in daemons:
            c.eq(d.stop(), 0, "daemon exit status")
            d.check_logs(c)
    for p in proxies:
        bad = p.problems()
        c.ok(not bad, f"{p.name} logged violations or errors:\n  " + "\n  ".join(bad[:20]))
        received = p.text().count("Request received")
        c.eq(received, p.sent, f"{p.name}: requests in its log")
    missing = sorted(contract.declared() - contract.seen - {(m, t, "500") for m, t, _ in
                                                            contract.operations()})
    c.ok(not missing, "declared answers never exercised: " +
         ", ".join(f"{m.upper()} {t} {code}" for m, t, code in missing))
    sent = sum(p.sent for p in proxies)
    print(f"{sent} requests through Prism, {run.direct_count} straight to a daemon; "
          f"{len(contract.seen)} of {len(contract.declared())} declared answers exercised "
          f"(the others: 500); {time.monotonic() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    root = sys.argv[4] if len(sys.argv) == 5 else "."
    prism = os.path.join(root, "tools", "node_modules", ".bin", "prism")
    try:
        version = subprocess.run([prism, "--version"], capture_output=True, text=True,
                                 timeout=60).stdout.strip()
    except OSError:
        version = ""
    if version != PRISM_VERSION:
        print(f"@stoplight/prism-cli {PRISM_VERSION} is not in {root}/tools "
              "(deploy/install-deps.sh installs it): skipping")
        sys.exit(77)
    try:
        import yaml  # noqa: F401
    except ImportError:
        print("python3-yaml is missing (deploy/install-deps.sh installs it)", file=sys.stderr)
        sys.exit(99)
    sys.exit(main({"prism": group_prism}, sys.argv))
