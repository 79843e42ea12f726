#!/usr/bin/python3
"""tests/integration/test_access.py — myoshared's access control and limits against abuse
(issue #4; docs/security.md), over real HTTP on 127.0.0.1 (suite 'integration').

usage: test_access.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

  auth     no token / wrong token / other scheme -> 401 with WWW-Authenticate; the right token
           (plain or sha256: in the file) -> 200/202; another client's job -> 404 for GET,
           HEAD, DELETE and events, exactly like a missing job; /livez open; SIGHUP reload
           (add, remove, a bad file keeps the old set); no token or digest in the logs; a bad
           token file at start exits 1; loopback only without tokens (non-loopback refused
           unless --insecure-no-auth), said in the start line
  tls      --tls-cert/--tls-key with a self-signed certificate made here (openssl): an HTTPS
           round trip (submit, poll, result) checked against the certificate; plain HTTP to
           it gets no HTTP answer; a missing or mismatched key exits 1
  limits   429 + Retry-After past the per-client rate (per token: another token is not
           slowed); streams per client (429, then free again); per-job limits -> 422 with the
           JSON pointer of the field; an oversize header -> 431
  slow     slowhttptest -H (slow headers, a byte a second) against --connection-timeout-s 3:
           the slow connections are cut by the server around the timeout while GET /livez
           and GET /v1/presets keep being served
issue #18 (hostile edges found by an outside review):
  head     heads up to --max-header-bytes are answered (202 with the id) and larger ones 431
           problem+json with nothing stored; a 2 kB request line of 500 query parameters is
           answered
  smuggle  request smuggling shapes (RFC 9112 §6.3, §5.1): Content-Length twice with other
           values, whitespace before a field's colon, a field line starting with ':', both
           Transfer-Encoding and Content-Length -> 400 and the connection closed, nothing
           accepted
  edges    optional whitespace around header values trimmed (a Bearer token followed by a tab,
           Idempotency-Key "k "); /metrics only for --metrics-token; a foreign job id answered
           no faster than an unknown one
  decode   40 concurrent 1 MiB bodies of `[0,0,...]`: every one answered, the daemon's peak
           RSS (VmHWM) under 256 MiB
"""
import hashlib
import http.client
import json
import os
import re
import shutil
import signal
import socket
import ssl
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import (LONG, SLOW, SMALL, Daemon, check_problem, main, mkdtemp,  # noqa: E402
                         parallel)

TOKEN_A = "alpha-7f3c9e1d2b8a4f60"
TOKEN_B = "bravo-0c5e8d7a6b9f1e23"  # in the file only as sha256:
TOKEN_C = "charlie-4d2f6a8c0e1b3957"
SHA_B = hashlib.sha256(TOKEN_B.encode()).hexdigest()
JOB_FMT = re.compile(r"^[0-9a-f]{32}$")


def bearer(token):
    return {"Authorization": f"Bearer {token}"}


def write_tokens(path, lines):
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.chmod(path, 0o600)


def start_fails(exe, args, timeout=20):
    """Runs the daemon expecting it to refuse to start: (exit code, stderr text)."""
    try:
        p = subprocess.run([exe] + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           timeout=timeout * SLOW)
        return p.returncode, p.stderr.decode("utf-8", "replace")
    except subprocess.TimeoutExpired:
        return None, "still running"


def listening_line(d, timeout=10):
    """The start line (written just after the port file: waited for)."""
    deadline = time.monotonic() + timeout * SLOW
    while time.monotonic() < deadline:
        for line in d.log_lines():
            if line.get("msg") == "listening":
                return line
        time.sleep(0.02)
    return {}


def wait_log(d, msg, count=1, timeout=10):
    deadline = time.monotonic() + timeout * SLOW
    while time.monotonic() < deadline:
        lines = [l for l in d.log_lines() if l.get("msg") == msg]
        if len(lines) >= count:
            return lines[count - 1]
        time.sleep(0.02)
    return None


# ------------------------------------------------------------------ auth
def group_auth(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-access-")
    tokens = os.path.join(tmp, "tokens")
    write_tokens(tokens, ["# test clients", "", TOKEN_A, f"  sha256:{SHA_B}  ", "# end"])
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens])
    try:
        c.ok(d.wait_ready_auth(TOKEN_A), "ready (with a token)")
        line = listening_line(d)
        c.eq(line.get("auth"), "bearer", "start line: auth")
        c.eq(line.get("tokens"), 2, "start line: token count")

        # no token, another scheme, a wrong token: 401 everywhere but /livez
        fake = "0123456789abcdef0123456789abcdef"
        for method, path, body in [("GET", "/readyz", None), ("GET", "/metrics", None),
                                   ("GET", "/v1/presets", None), ("POST", "/v1/jobs", SMALL),
                                   ("POST", "/v1/solve", SMALL), ("GET", f"/v1/jobs/{fake}", None),
                                   ("DELETE", f"/v1/jobs/{fake}", None),
                                   ("GET", f"/v1/jobs/{fake}/events", None),
                                   ("GET", "/no/such/path", None)]:
            r = d.request(method, path, body=body)
            check_problem(c, s, r, 401, f"{method} {path} without a token")
            c.eq(r.header("WWW-Authenticate"), 'Bearer realm="myoshare"',
                 f"{method} {path} without a token: challenge")
        r = d.get("/v1/presets", headers={"Authorization": "Basic YWxwaGE6YnJhdm8="})
        check_problem(c, s, r, 401, "Basic credentials")
        r = d.get("/v1/presets", headers=bearer(TOKEN_A + "x"))
        check_problem(c, s, r, 401, "a wrong token")
        c.eq(r.header("WWW-Authenticate"), 'Bearer realm="myoshare", error="invalid_token"',
             "a wrong token: challenge with error")
        r = d.get("/v1/presets", headers=bearer(SHA_B))  # the digest itself is no token
        check_problem(c, s, r, 401, "the digest of a token used as a token")
        r = d.get("/livez")
        c.eq(r.status, 200, "/livez needs no token")

        # the right tokens, either form; the scheme is case-insensitive
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_A)).status, 200, "token A")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_B)).status, 200, "token B (hashed)")
        c.eq(d.get("/v1/presets", headers={"Authorization": f"bearer {TOKEN_A}"}).status, 200,
             "lower-case scheme")
        c.eq(d.get("/metrics", headers=bearer(TOKEN_A)).status, 200, "metrics with a token")

        # ownership: A's job is A's alone; B gets exactly what a missing job gets
        r = d.post("/v1/jobs", SMALL, headers=bearer(TOKEN_A))
        c.eq(r.status, 202, "A submits")
        job = r.json().get("id", "") if r.status == 202 else ""
        c.ok(JOB_FMT.match(job), f"job id {job!r}")
        done = d.wait_final_auth(job, TOKEN_A)
        c.eq(done and done["status"], "succeeded", "A's job succeeded")
        c.eq(d.get(f"/v1/jobs/{job}", headers=bearer(TOKEN_A)).status, 200, "A reads its job")
        st, _, ev = d.ndjson(f"/v1/jobs/{job}/events", headers=bearer(TOKEN_A))
        c.eq(st, 200, "A streams its job's events")
        c.ok(ev and ev[-1]["type"] == "result", "A's stream ends with the result")
        missing = d.get(f"/v1/jobs/{fake}", headers=bearer(TOKEN_B))
        for method, path in [("GET", f"/v1/jobs/{job}"), ("DELETE", f"/v1/jobs/{job}"),
                             ("GET", f"/v1/jobs/{job}/events"), ("HEAD", f"/v1/jobs/{job}")]:
            r = d.request(method, path, headers=bearer(TOKEN_B))
            if method == "HEAD":
                c.eq(r.status, 404, "HEAD of another client's job")
                continue
            check_problem(c, s, r, 404, f"{method} {path} of another client's job")
            c.eq(r.body, missing.body, f"{method} of another client's job: body as for a "
                 "missing job")
        # initial_state after_job (issue 17): the final state of the caller's own finished job;
        # B naming A's job gets what a missing job gets, 404, and nothing is stored
        after = dict(SMALL, initial_state={"kind": "after_job", "job": job})
        for who, what in ((TOKEN_B, "another client's job"), (TOKEN_A, "a missing job")):
            body = dict(after, initial_state={"kind": "after_job",
                                              "job": job if who == TOKEN_B else fake})
            r = d.post("/v1/jobs", body, headers=bearer(who))
            p = check_problem(c, s, r, 404, f"after_job of {what}")
            c.ok(any(e.get("pointer") == "/initial_state/job" for e in p.get("errors", [])),
                 f"after_job of {what}: pointer /initial_state/job")
        r = d.post("/v1/jobs", after, headers=bearer(TOKEN_A))
        c.eq(r.status, 202, "A continues after its own job")
        chained = d.wait_final_auth(r.json().get("id", ""), TOKEN_A) if r.status == 202 else None
        c.eq(chained and chained["status"], "succeeded", "the continued job succeeded")
        if chained and done:
            for m0, m1 in zip(done["result"]["muscles"], chained["result"]["muscles"]):
                for k in ("active", "resting", "fatigued"):
                    c.eq(m1[k][0], m0[k][-1], f"{m0['name']} {k}: the first job's final state, "
                         "exactly")
        r = d.post("/v1/jobs", LONG, headers=bearer(TOKEN_A))
        long_job = r.json().get("id", "") if r.status == 202 else ""
        # a job that is still running has no final state: 409
        r = d.post("/v1/jobs", dict(SMALL, initial_state={"kind": "after_job", "job": long_job}),
                   headers=bearer(TOKEN_A))
        check_problem(c, s, r, 409, "after_job of a running job")
        r = d.request("DELETE", f"/v1/jobs/{long_job}", headers=bearer(TOKEN_B))
        c.eq(r.status, 404, "B cannot cancel A's running job")
        doc = d.job_auth(long_job, TOKEN_A)
        c.ok(doc and not doc.get("cancel_requested") and doc["status"] != "cancelled",
             f"A's job untouched by B's DELETE: {doc and doc.get('status')}")
        r = d.request("DELETE", f"/v1/jobs/{long_job}", headers=bearer(TOKEN_A))
        c.ok(r.status in (200, 202), f"A cancels its own job: {r.status}")

        # SIGHUP: A removed, C added, B kept
        write_tokens(tokens, [f"sha256:{SHA_B}", TOKEN_C])
        d.signal(signal.SIGHUP)
        line = wait_log(d, "auth tokens reloaded")
        c.ok(line is not None, "reload logged")
        c.eq(line and line.get("tokens"), 2, "reload: token count")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_A)).status, 401, "A revoked")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_C)).status, 200, "C added")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_B)).status, 200, "B kept")
        c.eq(d.get(f"/v1/jobs/{job}", headers=bearer(TOKEN_C)).status, 404,
             "C does not see A's job")
        # a bad file keeps the set in force
        write_tokens(tokens, [TOKEN_C, "sha256:nothex"])
        d.signal(signal.SIGHUP)
        line = wait_log(d, "auth tokens not reloaded: the previous set stays")
        c.ok(line is not None and line.get("level") == "error", "a bad file: an error logged")
        c.ok(line and "line 2" in line.get("error", ""), f"the error names the line: {line}")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_C)).status, 200, "C still in")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_B)).status, 200, "B still in")
        os.unlink(tokens)
        d.signal(signal.SIGHUP)
        c.ok(wait_log(d, "auth tokens not reloaded: the previous set stays", 2) is not None,
             "a missing file: an error logged")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_B)).status, 200, "B still in")
    finally:
        c.eq(d.stop(), 0, "exit status after SIGTERM")
        d.check_logs(c, forbidden=("elbow-flexors", TOKEN_A, TOKEN_B, TOKEN_C, SHA_B,
                                   hashlib.sha256(TOKEN_A.encode()).hexdigest(),
                                   hashlib.sha256(TOKEN_C.encode()).hexdigest()))

    # a bad token file at start: exit 1, and why
    bad = os.path.join(tmp, "bad-tokens")
    for lines, what in [(["ok-token", "two words"], "line 2"), (["# nothing"], "no token"),
                        ([f"sha256:{SHA_B[:10]}"], "line 1")]:
        write_tokens(bad, lines)
        rc, err = start_fails(exe, ["--listen", "127.0.0.1:0", "--auth-tokens", bad])
        c.eq(rc, 1, f"a bad token file ({what}): exit status")
        c.ok(what in err and "two words" not in err, f"a bad token file: says {what!r}: {err}")
    rc, err = start_fails(exe, ["--listen", "127.0.0.1:0", "--auth-tokens", bad + ".missing"])
    c.eq(rc, 1, "a missing token file: exit status")

    # without tokens: loopback only, and the start line says so
    d = Daemon(exe, ["--workers", "1"])
    try:
        c.ok("loopback only" in listening_line(d).get("access", ""),
             f"start line without tokens: {listening_line(d)}")
        c.eq(listening_line(d).get("auth"), "none", "start line: auth none")
        c.eq(d.get("/v1/presets").status, 200, "no auth: open on loopback")
    finally:
        d.stop()
    for addr in ("0.0.0.0:0", "[::]:0"):
        rc, err = start_fails(exe, ["--listen", addr, "--workers", "1"])
        c.eq(rc, 1, f"{addr} without tokens: refused")
        c.ok("--auth-tokens" in err and "--insecure-no-auth" in err,
             f"{addr} without tokens: says how: {err[-300:]}")
    for extra, what in [(["--insecure-no-auth"], "OPEN"),
                        (["--auth-tokens", os.path.join(tmp, "tokens2")], None)]:
        write_tokens(os.path.join(tmp, "tokens2"), [TOKEN_A])
        # bound on every address for a moment; the test talks to 127.0.0.1 only
        d = Daemon(exe, ["--workers", "1", "--listen", "0.0.0.0:0"] + extra)
        try:
            line = listening_line(d)
            c.eq(line.get("listen"), "0.0.0.0:0", f"non-loopback with {extra[0]}: started")
            if what:
                c.ok(what in line.get("access", ""), f"--insecure-no-auth said: {line}")
            else:
                c.eq(d.get("/v1/presets").status, 401, "non-loopback with tokens: 401")
        finally:
            d.stop()


# ------------------------------------------------------------------ tls
def make_cert(tmp, name="127.0.0.1"):
    key, cert = os.path.join(tmp, "key.pem"), os.path.join(tmp, "cert.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                    "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", key, "-out", cert,
                    "-days", "2", "-subj", f"/CN={name}", "-addext",
                    f"subjectAltName=IP:{name}"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return cert, key


def group_tls(c, exe, cli, root, s):
    if shutil.which("openssl") is None:
        print("no openssl: skipping")
        sys.exit(77)
    tmp = mkdtemp("myoshare-tls-")
    cert, key = make_cert(tmp)
    tokens = os.path.join(tmp, "tokens")
    write_tokens(tokens, [TOKEN_A])
    d = Daemon(exe, ["--workers", "1", "--tls-cert", cert, "--tls-key", key,
                     "--auth-tokens", tokens])
    try:
        line = listening_line(d)
        c.eq(line.get("tls"), True, "start line: tls")
        c.ok(line.get("url", "").startswith("https://"), f"start line url: {line.get('url')}")
        ctx = ssl.create_default_context(cafile=cert)  # verifies the chain and the IP SAN

        def https(method, path, body=None, token=TOKEN_A):
            conn = http.client.HTTPSConnection("127.0.0.1", d.port, context=ctx,
                                               timeout=60 * SLOW)
            try:
                h = bearer(token) if token else {}
                data = json.dumps(body).encode() if body is not None else None
                if data is not None:
                    h["Content-Type"] = "application/json"
                conn.request(method, path, body=data, headers=h)
                r = conn.getresponse()
                return r.status, r.read(), conn.sock.version() if conn.sock else None
            finally:
                conn.close()

        st, body, version = https("GET", "/livez", token=None)
        c.eq(st, 200, "HTTPS /livez")
        c.ok(version in ("TLSv1.2", "TLSv1.3"), f"TLS version {version}")
        st, body, _ = https("GET", "/v1/presets", token=None)
        c.eq(st, 401, "HTTPS without a token: 401")
        st, body, _ = https("POST", "/v1/jobs", SMALL)
        c.eq(st, 202, "HTTPS submit")
        job = json.loads(body).get("id", "") if st == 202 else ""
        deadline = time.monotonic() + 60 * SLOW
        doc = {}
        while time.monotonic() < deadline:
            st, body, _ = https("GET", f"/v1/jobs/{job}")
            doc = json.loads(body) if st == 200 else {}
            if doc.get("status") in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.05)
        c.eq(doc.get("status"), "succeeded", "HTTPS: the job succeeded")
        c.ok(doc.get("result", {}).get("solver", {}).get("status") is not None,
             "HTTPS: the result is served")
        # a client that does not trust the certificate is refused by its own check
        try:
            conn = http.client.HTTPSConnection("127.0.0.1", d.port,
                                               context=ssl.create_default_context(),
                                               timeout=10 * SLOW)
            conn.request("GET", "/livez")
            conn.getresponse()
            c.ok(False, "an untrusted certificate was accepted")
        except ssl.SSLError:
            c.ok(True, "")
        finally:
            conn.close()
        # plain HTTP to the TLS port: no HTTP answer
        sock = socket.create_connection(("127.0.0.1", d.port), timeout=10 * SLOW)
        try:
            sock.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
            got = b""
            try:
                while True:
                    chunk = sock.recv(4096)
                    if not chunk:
                        break
                    got += chunk
            except (socket.timeout, ConnectionResetError):
                pass
            c.ok(not got.startswith(b"HTTP/"), f"plain HTTP to the TLS port: {got[:40]!r}")
        finally:
            sock.close()
        c.eq(https("GET", "/livez", token=None)[0], 200, "still serving after the plain client")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c, forbidden=("elbow-flexors", TOKEN_A, "PRIVATE KEY"))
    # clear errors at start
    other = os.path.join(tmp, "other")
    os.mkdir(other)
    _, other_key = make_cert(other)
    for args, what in [(["--tls-cert", cert], "go together"),
                       (["--tls-cert", cert, "--tls-key", key + ".missing"], "cannot read"),
                       (["--tls-cert", tokens, "--tls-key", key], "not a PEM file"),
                       (["--tls-cert", cert, "--tls-key", other_key], "TLS certificate")]:
        rc, err = start_fails(exe, ["--listen", "127.0.0.1:0", "--workers", "1"] + args)
        c.eq(rc, 1, f"TLS misconfigured ({what}): exit status")
        c.ok(what in err, f"TLS misconfigured: says {what!r}: {err[-300:]}")


# ------------------------------------------------------------------ limits
def group_limits(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-limits-")
    tokens = os.path.join(tmp, "tokens")
    write_tokens(tokens, [TOKEN_A, TOKEN_B])
    # rate: a bucket of 5, refilled at one every 2 s; streams: 2 per client
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens, "--rate-limit", "0.5",
                     "--rate-burst", "5", "--max-streams-per-client", "2",
                     "--heartbeat-s", "0.2", "--max-muscles", "2", "--max-intervals", "100",
                     "--max-horizon-s", "10", "--max-time-limit-s", "30",
                     "--max-header-bytes", "4096", "--max-phases", "2"])
    try:
        codes = [d.get("/v1/presets", headers=bearer(TOKEN_A)) for _ in range(20)]
        ok = [r for r in codes if r.status == 200]
        limited = [r for r in codes if r.status == 429]
        c.ok(5 <= len(ok) <= 8, f"rate: the burst passes, then little: {len(ok)} of 20 were 200")
        c.eq(len(ok) + len(limited), 20, "rate: every other answer is 429")
        if limited:
            r = limited[0]
            check_problem(c, s, r, 429, "rate limited")
            ra = r.header("Retry-After")
            c.ok(ra is not None and ra.isdigit() and 1 <= int(ra) <= 3, f"Retry-After {ra}")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_B)).status, 200,
             "rate: another token has its own bucket")
        c.ok(all(d.get("/livez").status == 200 for _ in range(20)), "rate: /livez is exempt")
        # wait for the bucket to refill (4 tokens: 8 s) rather than guessing
        deadline = time.monotonic() + 30 * SLOW
        st = 429
        while time.monotonic() < deadline and st == 429:
            time.sleep(0.5)
            st = d.get("/v1/jobs/0123456789abcdef0123456789abcdef",
                       headers=bearer(TOKEN_A)).status
        c.eq(st, 404, "rate: A served again after a wait")

        # per-job limits: 422 with the pointer of the field (B, whose bucket is fuller)
        muscles = [{"name": f"m{i}", "f0max_n": 500, "moment_arm_m": 0.03} for i in range(3)]
        cases = [({"muscles": muscles, "load": {"weight_n": 20}, "objective": {"kind": "activation"},
                   "horizon_s": 5}, "/muscles"),
                 (dict(SMALL, discretization={"intervals": 101}), "/discretization/intervals"),
                 (dict(SMALL, horizon_s=11), "/horizon_s"),
                 (dict(SMALL, solver={"time_limit_s": 31}), "/solver/time_limit_s"),
                 (dict(SMALL, load={"profile": {"phases": [{"duration_s": 1, "fraction": 1}] * 3,
                                                "repeat": True}}), "/load/profile/phases")]
        for body, pointer in cases:
            time.sleep(2.1)  # one request's worth of refill: this part is not about the rate
            r = d.post("/v1/jobs", body, headers=bearer(TOKEN_B))
            doc = check_problem(c, s, r, 422, f"limit {pointer}")
            ptrs = [e.get("pointer") for e in doc.get("errors", [])]
            c.ok(pointer in ptrs, f"limit {pointer}: pointer in {ptrs}")
            c.ok(any("configured limit" in e.get("message", "") or "at most" in
                     e.get("message", "") for e in doc.get("errors", [])),
                 f"limit {pointer}: a clear message: {doc.get('errors')}")

        # an oversize header: libmicrohttpd answers 431 (not problem+json: it is its own)
        time.sleep(2.1)
        st, _ = d.raw(b"GET /v1/presets HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " +
                      TOKEN_B.encode() + b"\r\nX-Pad: " + b"a" * 6000 + b"\r\n\r\n")
        c.eq(st, 431, "oversize header: 431")
        time.sleep(2.1)
        st, _ = d.raw(b"GET /v1/presets HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " +
                      TOKEN_B.encode() + b"\r\nX-Pad: " + b"a" * 2000 + b"\r\n\r\n")
        c.eq(st, 200, "a header within the limit: 200")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c, forbidden=("elbow-flexors", TOKEN_A, TOKEN_B))

    # streams per client: 2 open on a queued job, the third is 429, then one frees a slot
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens, "--max-streams-per-client", "2",
                     "--heartbeat-s", "0.2"])
    try:
        c.ok(d.wait_ready_auth(TOKEN_A), "ready")
        run = d.post("/v1/jobs", LONG, headers=bearer(TOKEN_A)).json()["id"]
        queued = d.post("/v1/jobs", LONG, headers=bearer(TOKEN_A)).json()["id"]
        path = f"/v1/jobs/{queued}/events"
        s1 = d.stream(path, headers=bearer(TOKEN_A))
        s2 = d.stream(path, headers=bearer(TOKEN_A))
        c.eq((s1[1].status, s2[1].status), (200, 200), "two streams open")
        r = d.get(path, headers=bearer(TOKEN_A))
        doc = check_problem(c, s, r, 429, "a third stream")
        c.ok("stream" in doc.get("detail", ""), f"a third stream: why: {doc.get('detail')}")
        c.ok(r.header("Retry-After") is not None, "a third stream: Retry-After")
        r = d.post("/v1/solve", SMALL, headers=bearer(TOKEN_A))
        check_problem(c, s, r, 429, "POST /v1/solve beyond the streams")
        c.eq(d.get(f"/v1/jobs/{queued}", headers=bearer(TOKEN_A)).status, 200,
             "plain requests still served")
        c.eq(d.request("HEAD", path, headers=bearer(TOKEN_A)).status, 200,
             "HEAD of the events is no stream")
        s1[0].close()  # the server notices at its next heartbeat write
        deadline = time.monotonic() + 20 * SLOW
        freed = False
        while time.monotonic() < deadline and not freed:
            conn, resp = d.stream(path, headers=bearer(TOKEN_A))
            freed = resp.status == 200
            if not freed:
                resp.read()
                conn.close()
                time.sleep(0.1)
        c.ok(freed, "a closed stream frees its slot")
        for job in (queued, run):
            d.request("DELETE", f"/v1/jobs/{job}", headers=bearer(TOKEN_A))
        if freed:
            conn.close()
        s2[0].close()
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c, forbidden=("elbow-flexors", TOKEN_A, TOKEN_B))


# ------------------------------------------------------------------ slow
def group_slow(c, exe, cli, root, s):
    if shutil.which("slowhttptest") is None:
        print("no slowhttptest: skipping")
        sys.exit(77)
    tmp = mkdtemp("myoshare-slow-")
    timeout_s = 3
    d = Daemon(exe, ["--workers", "1", "--connection-timeout-s", str(timeout_s),
                     "--max-connections", "512", "--max-connections-per-ip", "256"])
    served, failed = [0], []
    stop = threading.Event()

    def normal_client():
        while not stop.is_set():
            for path in ("/livez", "/v1/presets"):
                try:
                    r = d.get(path, timeout=10)
                    if r.status == 200:
                        served[0] += 1
                    else:
                        failed.append(r.status)
                except OSError as e:
                    failed.append(repr(e))
            time.sleep(0.1)

    try:
        t = threading.Thread(target=normal_client)
        t.start()
        # 100 connections, each sending a header line of at most 10 bytes every second
        out = os.path.join(tmp, "slow")
        length = 15
        t0 = time.time()
        p = subprocess.run(["slowhttptest", "-H", "-c", "100", "-r", "50", "-i", "1",
                            "-x", "10", "-s", "8192", "-l", str(length), "-p", "3", "-g",
                            "-o", out, "-u", f"http://127.0.0.1:{d.port}/v1/presets"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           timeout=(length + 60) * SLOW)
        stop.set()
        t.join()
        text = re.sub(r"\x1b\[[0-9;]*m", "", p.stdout.decode("utf-8", "replace"))
        rows = []
        with open(out + ".csv") as f:
            for line in f.read().splitlines()[1:]:
                parts = line.split(",")
                if len(parts) == 5 and parts[0].isdigit():
                    rows.append([int(x) for x in parts])
        # seconds, closed, pending, connected, service available
        summary = {"seconds": rows[-1][0] if rows else None,
                   "max_connected": max((r[3] for r in rows), default=0),
                   "closed": max((r[1] for r in rows), default=0),
                   "service_available_every_second": all(r[4] > 0 for r in rows),
                   "normal_requests_served": served[0], "normal_requests_failed": len(failed)}
        print("slowhttptest:", json.dumps(summary), flush=True)
        print("\n".join(text.splitlines()[-10:]), flush=True)
        cuts = [l for l in d.log_lines()
                if l.get("msg") == "connection closed: the request did not arrive in time"]
        print(f"server-side cuts logged: {len(cuts)}", flush=True)
        cut_metric = d.metrics().get("myoshare_http_deadline_closed_total")
        c.eq(cut_metric, float(len(cuts)), "the metric counts the logged cuts")
        c.ok(rows, "slowhttptest wrote its CSV")
        c.ok(summary["max_connected"] >= 50, f"the attack connected: {summary}")
        # (a) normal requests kept being served, every one of them
        c.ok(served[0] >= 20, f"normal requests served during the attack: {served[0]}")
        c.eq(failed, [], "normal requests that failed during the attack")
        # (b) the server cut the slow connections near the timeout: each of the 100 closed
        # by our deadline (logged), none lived to the end of the 15 s test
        c.ok(len(cuts) >= 90, f"slow connections cut by the server: {len(cuts)} of 100")
        # slowhttptest ends early when the server has closed all its connections; its CSV
        # misses the last second, so its own exit reason is the witness
        c.ok("No open connections left" in text,
             f"slowhttptest ended because the server closed every connection: {text[-300:]}")
        c.ok(summary["seconds"] is not None and summary["seconds"] < length,
             f"no slow connection lived to the end of the {length} s attack: {summary}")
        if cuts:
            from datetime import datetime
            at = [datetime.strptime(l["ts"], "%Y-%m-%dT%H:%M:%S.%fZ").timestamp() for l in cuts]
            print(f"cuts from {min(at) - t0:.1f} s to {max(at) - t0:.1f} s after the "
                  f"attack began (timeout {timeout_s} s)", flush=True)
            c.ok(min(at) - t0 >= timeout_s - 0.5,
                 f"no connection was cut before the timeout: first at {min(at) - t0:.1f} s")
    finally:
        stop.set()
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


# ------------------------------------------------------------------ issue #18
def exchange_all(port, data, timeout=10):
    """Sends raw bytes and reads until the server closes (or the timeout): (bytes, closed)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout * SLOW)
    got = b""
    closed = False
    try:
        s.sendall(data)
        while True:
            try:
                chunk = s.recv(65536)
            except socket.timeout:
                break
            except ConnectionResetError:
                closed = True
                break
            if not chunk:
                closed = True
                break
            got += chunk
    finally:
        s.close()
    return got, closed


def heads(data):
    """The responses of an answer: [(status, {header: value}, body)] (Content-Length framed)."""
    out = []
    while data.startswith(b"HTTP/1."):
        head, sep, rest = data.partition(b"\r\n\r\n")
        if not sep:
            break
        lines = head.decode("latin-1").split("\r\n")
        hdrs = {}
        for line in lines[1:]:
            k, _, v = line.partition(":")
            hdrs[k.strip().lower()] = v.strip()
        n = int(hdrs.get("content-length", "0") or 0)
        out.append((int(lines[0].split()[1]), hdrs, rest[:n]))
        data = rest[n:]
    return out


def post_head(body, extra=b""):
    return (b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" + extra +
            b"Content-Length: %d\r\n\r\n" % len(body) + body)


def group_head(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1", "--max-header-bytes", "32768"])
    try:
        c.ok(d.wait_ready(), "ready")
        body = json.dumps(dict(SMALL, solver={"time_limit_s": 1})).encode()
        accepted = 0
        close = b"Connection: close\r\n"
        base = len(post_head(body, close + b"X-Pad: \r\n")) - len(body)
        # heads of 31.5 kB to 33 kB: the review's 32.2-32.4 kB among them
        for size in list(range(31500, 32768, 97)) + [32760, 32768, 32769, 32800, 33000]:
            pad = b"a" * (size - base)
            req = post_head(body, close + b"X-Pad: " + pad + b"\r\n")
            head_len = len(req) - len(body)
            data, closed = exchange_all(d.port, req, timeout=10)
            got = heads(data)
            if not c.ok(got, f"head of {head_len} bytes: no answer ({data[:80]!r})"):
                continue
            st, h, b = got[0]
            if head_len <= 32768 - 8:  # (where the final CRLF is counted is the library's)
                c.eq(st, 202, f"head of {head_len} bytes (within the limit): status")
            if st == 202:
                accepted += 1
                c.ok(h.get("location", "").startswith("/v1/jobs/"),
                     f"head of {head_len} bytes: 202 with a Location")
            else:
                c.eq(st, 431, f"head of {head_len} bytes: status")
                c.eq(h.get("content-type"), "application/problem+json",
                     f"head of {head_len} bytes: 431 is a problem document")
                c.ok(b'"status":431' in b, f"head of {head_len} bytes: problem body {b[:200]!r}")
                c.ok(closed, f"head of {head_len} bytes: connection closed after the 431")
        m = d.metrics()
        c.eq(m.get("myoshare_jobs_submitted_total"), float(accepted),
             "jobs stored = 202s answered (nothing stored for a 431, no 202 unsent)")
        # a request line of 2 kB: 500 query parameters
        q = "&".join(f"p{i}={i}" for i in range(500))
        data, _ = exchange_all(d.port, f"GET /v1/presets?{q} HTTP/1.1\r\nHost: x\r\n"
                               "Connection: close\r\n\r\n".encode())
        got = heads(data)
        c.ok(got and got[0][0] == 200, f"500 query parameters ({len(q)} bytes): {data[:60]!r}")
        # a head well over the limit: our 431, a problem document
        data, closed = exchange_all(d.port, b"GET /v1/presets HTTP/1.1\r\nHost: x\r\nX-Pad: " +
                                    b"a" * 40000 + b"\r\n\r\n")
        got = heads(data)
        c.ok(got and got[0][0] == 431 and got[0][1].get("content-type") ==
             "application/problem+json", f"a 40 kB header: 431 problem+json: {data[:300]!r}")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


def group_smuggle(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1"])
    try:
        c.ok(d.wait_ready(), "ready")
        body = json.dumps(SMALL).encode()
        second = b"GET /v1/presets HTTP/1.1\r\nHost: x\r\n\r\n"
        shapes = [
            ("two Content-Length values",
             b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
             b"Content-Length: %d\r\nContent-Length: %d\r\n\r\n" % (len(body), len(body) + len(second))
             + body + second),
            ("whitespace before the colon",
             b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
             b"Transfer-Encoding : chunked\r\nContent-Length: %d\r\n\r\n" % len(body) + body),
            ("Transfer-Encoding beside Content-Length",
             b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
             b"Transfer-Encoding: chunked\r\nContent-Length: %d\r\n\r\n" % len(body) + body),
            ("a GET with two Content-Length values",
             b"GET /v1/presets HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nContent-Length: 38"
             b"\r\n\r\n" + second),
        ]
        for what, req in shapes:
            data, closed = exchange_all(d.port, req)
            got = heads(data)
            c.ok(got, f"{what}: an answer ({data[:100]!r})")
            if got:
                c.eq(got[0][0], 400, f"{what}: status")
                c.eq(got[0][1].get("content-type"), "application/problem+json",
                     f"{what}: a problem document")
            c.eq(len(got), 1, f"{what}: one answer (no second request read from the body)")
            c.ok(closed, f"{what}: connection closed")
        # a field line starting with ':' ends the head for libmicrohttpd, which hides it: the
        # daemon cannot refuse it (docs/security.md; nginx drops such a line). What it can
        # hold to: the submission behind it is refused (no Content-Length in the head that
        # ended) and the connection closed, nothing accepted
        data, closed = exchange_all(d.port, b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\n: x\r\n"
                                    b"Content-Type: application/json\r\nContent-Length: %d\r\n"
                                    b"\r\n" % len(body) + body)
        got = heads(data)
        c.ok(got and got[0][0] == 411 and len(got) == 1 and closed,
             f"a field line starting with ':': 411, closed: {data[:100]!r}")
        c.eq(d.metrics().get("myoshare_jobs_submitted_total"), 0.0, "nothing accepted")
        # the same Content-Length twice is one length (RFC 9110 §8.6 allows the list)
        data, _ = exchange_all(d.port, b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: "
                               b"application/json\r\nConnection: close\r\nContent-Length: %d\r\n"
                               b"Content-Length: %d\r\n\r\n" % (len(body), len(body)) + body)
        got = heads(data)
        c.ok(got and got[0][0] == 202, f"the same Content-Length twice: 202 ({data[:80]!r})")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


def group_edges(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-edges-")
    tokens, mtoken = os.path.join(tmp, "tokens"), os.path.join(tmp, "metrics-token")
    write_tokens(tokens, [TOKEN_A, TOKEN_B])
    write_tokens(mtoken, [TOKEN_C])
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens, "--metrics-token", mtoken])
    try:
        c.ok(d.wait_ready_auth(TOKEN_A), "ready")
        # optional whitespace around a value is not part of it (RFC 9110 §5.5)
        for v in (f"Bearer {TOKEN_A}\t", f"Bearer {TOKEN_A} ", f"\tBearer {TOKEN_A}"):
            st, _ = d.raw(f"GET /v1/presets HTTP/1.1\r\nHost: x\r\nAuthorization: {v}\r\n"
                          "Connection: close\r\n\r\n".encode())
            c.eq(st, 200, f"Authorization {v!r}")
        h = dict(bearer(TOKEN_A), **{"Idempotency-Key": "k"})
        r1 = d.post("/v1/jobs", SMALL, h)
        c.eq(r1.status, 202, "submit with key k")
        body = json.dumps(SMALL).encode()
        for key in (b"k ", b"k\t", b" k"):
            data, _ = exchange_all(d.port, post_head(
                body, b"Connection: close\r\nAuthorization: Bearer " + TOKEN_A.encode() +
                b"\r\nIdempotency-Key: " + key + b"\r\n"))
            got = heads(data)
            c.ok(got and got[0][0] == 200 and got[0][1].get("location") ==
                 r1.header("Location"), f"Idempotency-Key {key!r} is the key k: {data[:120]!r}")
        # /metrics: only the metrics token; a client's token is 403, none 401
        r = d.get("/metrics", headers=bearer(TOKEN_A))
        check_problem(c, s, r, 403, "/metrics with a client's token")
        c.eq(d.get("/metrics").status, 401, "/metrics without a token")
        r = d.get("/metrics", headers=bearer(TOKEN_C))
        c.eq(r.status, 200, "/metrics with the metrics token")
        c.ok(b"myoshare_jobs_submitted_total" in r.body, "metrics served")
        c.eq(d.get("/v1/presets", headers=bearer(TOKEN_C)).status, 401,
             "the metrics token is no client token")
        # a foreign job id takes the path of an unknown one: answered no faster. Medians of
        # interleaved requests on one connection each (the same load for both)
        job = r1.json()["id"]
        d.wait_final_auth(job, TOKEN_A)
        unknown = "0123456789abcdef0123456789abcdef"

        # the same answer, byte for byte but the Date: nothing in it tells the two apart
        fa_r = d.get(f"/v1/jobs/{job}", headers=bearer(TOKEN_B))
        un_r = d.get(f"/v1/jobs/{unknown}", headers=bearer(TOKEN_B))
        c.eq((fa_r.status, fa_r.body, [h for h in fa_r.headers if h[0].lower() != "date"]),
             (un_r.status, un_r.body, [h for h in un_r.headers if h[0].lower() != "date"]),
             "a foreign id and an unknown one get the same answer")
        conns = {}

        def timed(path):
            conn = conns.setdefault(path, d.conn())  # kept alive: only the answer is timed
            t0 = time.perf_counter()
            conn.request("GET", path, headers=bearer(TOKEN_B))
            rr = conn.getresponse()
            rr.read()
            return time.perf_counter() - t0, rr.status

        # up to five rounds: one round on a loaded machine can be off, five in a row are not
        # (before the fix every round was 0.76-0.79)
        ratios = []
        for _ in range(5):
            fa, un = [], []
            for _ in range(150):
                t, st1 = timed(f"/v1/jobs/{job}")
                u, st2 = timed(f"/v1/jobs/{unknown}")
                if st1 == 404 and st2 == 404:
                    fa.append(t)
                    un.append(u)
            fa.sort()
            un.sort()
            if fa:
                ratios.append(fa[len(fa) // 2] / un[len(un) // 2])
            if ratios and ratios[-1] >= 0.9:
                break
        for conn in conns.values():
            conn.close()
        print(f"foreign/unknown median time ratios: {[round(x, 3) for x in ratios]}", flush=True)
        c.ok(ratios and max(ratios) >= 0.9,
             f"a foreign id is answered as slowly as an unknown one: ratios {ratios}")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c, forbidden=("elbow-flexors", TOKEN_A, TOKEN_B, TOKEN_C))


def peak_rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    return None


def group_decode(c, exe, cli, root, s):
    d = Daemon(exe, ["--workers", "1"])
    try:
        c.ok(d.wait_ready(), "ready")
        n = 1 << 20
        body = b"[" + b"0," * ((n - 3) // 2) + b"0]"  # 524287 values in 1 MiB
        before = peak_rss_kib(d.proc.pid)

        def one(_):
            try:
                r = d.post("/v1/jobs", body, {"Content-Type": "application/json"})
                return r.status
            except OSError as e:
                return repr(e)

        statuses = parallel(one, list(range(40)))
        peak = peak_rss_kib(d.proc.pid)
        print(f"40 x 1 MiB [0,0,...]: statuses {sorted(set(map(str, statuses)))}, peak RSS "
              f"{before} KiB before, {peak} KiB after", flush=True)
        c.ok(all(st in (422, 503) for st in statuses), f"every request answered: {statuses}")
        c.ok(peak is not None and peak < 256 * 1024, f"peak RSS {peak} KiB under 256 MiB")
        c.eq(d.get("/livez").status, 200, "still serving")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)


GROUPS = {"auth": group_auth, "tls": group_tls, "limits": group_limits, "slow": group_slow,
          "head": group_head, "smuggle": group_smuggle, "edges": group_edges,
          "decode": group_decode}

if __name__ == "__main__":
    sys.exit(main(GROUPS, sys.argv))
