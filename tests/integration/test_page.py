#!/usr/bin/python3
"""tests/integration/test_page.py — the planning page's files and CORS (issue #20), over real
HTTP on 127.0.0.1 (suite 'integration'; the page in a browser: tests/browser/).

usage: test_page.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT

  cors   --cors-origin A (twice: A and B listed): a preflight from A is 204 with the allowed
         methods of the path, the allowed request headers (Authorization, Content-Type,
         Idempotency-Key, Last-Event-ID) and Max-Age, before and without authentication
         (with --auth-tokens); actual answers to A (202 with Location, 200, 401, 404, 422, 429
         with Retry-After, the event stream) carry Access-Control-Allow-Origin: A, Vary: Origin
         and Access-Control-Expose-Headers: Location, Retry-After; an origin not listed gets
         no CORS header at all (its preflight is answered as any OPTIONS: 401 with tokens,
         405 without); without --cors-origin no CORS header and no Vary; bad --cors-origin
         values are usage errors (exit 2)
  page   GET / is the page (text/html, the strict Content-Security-Policy, nosniff,
         X-Frame-Options), /app.js and /app.css and the charting library from --asset-dir are
         served with their types and the bytes of their files; HEAD; / needs no token with
         --auth-tokens (the API still does); POST / is 405; a --asset-dir without the library
         still starts (a warning in the log, the library 404); the start line names the
         asset directory and the page's size
  list   GET /v1/jobs: a token's own jobs only, newest first, ?limit=, a bad limit 400, HEAD,
         without a token 401, the state of a running job, the same list after a restart
         (from the store)
"""
import os
import subprocess
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import LONG, SLOW, SMALL, Daemon, check_problem, main, mkdtemp  # noqa: E402

TOKEN = "page-cors-5e2b7d90c4a1f386"
ORIGIN_A = "http://127.0.0.1:9"
ORIGIN_B = "https://planner.example.org"
OTHER = "http://127.0.0.1:10"
ALLOW_HEADERS = "Authorization, Content-Type, Idempotency-Key, Last-Event-ID"
LIBRARY = "/usr/share/javascript/dygraphs"


def bearer(extra=None):
    h = {"Authorization": f"Bearer {TOKEN}"}
    h.update(extra or {})
    return h


def cors_headers(r):
    return {k.lower(): v for k, v in r.headers if k.lower().startswith("access-control-")}


def write_tokens(path):
    with open(path, "w") as f:
        f.write(TOKEN + "\n")
    os.chmod(path, 0o600)


def listening_line(d):
    for line in d.log_lines():
        if line.get("msg") == "listening":
            return line
    return {}


# ------------------------------------------------------------------ cors
def check_allowed(c, r, origin, what):
    c.eq(r.header("Access-Control-Allow-Origin"), origin, f"{what}: Allow-Origin")
    c.eq(r.header("Access-Control-Expose-Headers"), "Location, Retry-After",
         f"{what}: Expose-Headers")
    c.eq(r.header("Vary"), "Origin", f"{what}: Vary")


def group_cors(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-cors-")
    tokens = os.path.join(tmp, "tokens")
    write_tokens(tokens)
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens, "--cors-origin", ORIGIN_A,
                     "--cors-origin=" + ORIGIN_B, "--rate-limit", "1", "--rate-burst", "30"])
    try:
        c.ok(d.wait_ready_auth(TOKEN), "ready")
        c.eq(listening_line(d).get("cors_origins"), 2, "start line: CORS origins")
        fake = "0123456789abcdef0123456789abcdef"
        # preflights: before authentication, per path
        for path, methods, asked in [("/v1/jobs", "GET, HEAD, POST", "POST"),
                                     (f"/v1/jobs/{fake}", "GET, HEAD, DELETE", "DELETE"),
                                     (f"/v1/jobs/{fake}/events", "GET, HEAD", "GET"),
                                     ("/v1/solve", "POST", "POST"),
                                     ("/v1/presets", "GET, HEAD", "GET")]:
            for origin in (ORIGIN_A, ORIGIN_B):
                r = d.request("OPTIONS", path, headers={
                    "Origin": origin, "Access-Control-Request-Method": asked,
                    "Access-Control-Request-Headers": "authorization,content-type,idempotency-key"})
                what = f"preflight {path} from {origin}"
                c.eq(r.status, 204, f"{what}: status")
                c.eq(r.body, b"", f"{what}: no body")
                check_allowed(c, r, origin, what)
                c.eq(r.header("Access-Control-Allow-Methods"), methods, f"{what}: methods")
                c.eq(r.header("Access-Control-Allow-Headers"), ALLOW_HEADERS, f"{what}: headers")
                c.eq(r.header("Access-Control-Max-Age"), "600", f"{what}: Max-Age")
                c.eq(r.header("Access-Control-Allow-Credentials"), None,
                     f"{what}: no credentials (bearer tokens, not cookies)")
        # a preflight from an origin not listed: no CORS header, answered as any OPTIONS
        r = d.request("OPTIONS", "/v1/jobs", headers={"Origin": OTHER,
                                                      "Access-Control-Request-Method": "POST"})
        check_problem(c, s, r, 401, "preflight from another origin (with tokens)")
        c.eq(cors_headers(r), {}, "preflight from another origin: no CORS header")
        c.eq(r.header("Vary"), "Origin", "preflight from another origin: Vary")
        # an OPTIONS without Access-Control-Request-Method is no preflight
        r = d.request("OPTIONS", "/v1/jobs", headers=bearer({"Origin": ORIGIN_A}))
        check_problem(c, s, r, 405, "OPTIONS that is no preflight")
        c.eq(r.header("Allow"), "GET, HEAD, POST", "OPTIONS that is no preflight: Allow")
        # a near miss of an allowed origin is another origin
        for near in (ORIGIN_A + "/", ORIGIN_A.upper(), "http://127.0.0.1:90", "null"):
            r = d.request("OPTIONS", "/v1/jobs", headers={"Origin": near,
                                                          "Access-Control-Request-Method": "POST"})
            c.eq(r.status, 401, f"preflight from {near!r}: not allowed")
            c.eq(cors_headers(r), {}, f"preflight from {near!r}: no CORS header")

        # actual requests from A: submit, read, stream, errors
        r = d.post("/v1/jobs", SMALL, headers=bearer({"Origin": ORIGIN_A}))
        c.eq(r.status, 202, "submit from A")
        check_allowed(c, r, ORIGIN_A, "submit from A")
        job = r.json()["id"]
        c.eq(r.header("Location"), f"/v1/jobs/{job}", "submit from A: Location")
        st, hdrs, events = d.ndjson(f"/v1/jobs/{job}/events", headers=bearer({"Origin": ORIGIN_A}))
        c.eq(st, 200, "the stream to A")
        c.eq(dict((k.lower(), v) for k, v in hdrs).get("access-control-allow-origin"), ORIGIN_A,
             "the stream to A: Allow-Origin")
        c.ok(events and events[-1].get("type") == "result", "the stream to A ends with the result")
        r = d.request("GET", f"/v1/jobs/{job}/events", headers=bearer({"Origin": ORIGIN_A,
                                                                         "Last-Event-ID": "2"}))
        c.eq(r.status, 200, "a resumed stream to A")
        check_allowed(c, r, ORIGIN_A, "a resumed stream to A")
        r = d.get(f"/v1/jobs/{job}", headers=bearer({"Origin": ORIGIN_B}))
        c.eq(r.status, 200, "the job read from B")
        check_allowed(c, r, ORIGIN_B, "the job read from B")
        r = d.get(f"/v1/jobs/{job}", headers={"Origin": ORIGIN_A})
        check_problem(c, s, r, 401, "no token from A")
        check_allowed(c, r, ORIGIN_A, "no token from A (a front-end can read why)")
        r = d.get(f"/v1/jobs/{fake}", headers=bearer({"Origin": ORIGIN_A}))
        check_problem(c, s, r, 404, "a missing job from A")
        check_allowed(c, r, ORIGIN_A, "a missing job from A")
        r = d.post("/v1/jobs", dict(SMALL, horizon_s=-1), headers=bearer({"Origin": ORIGIN_A}))
        doc = check_problem(c, s, r, 422, "an invalid job from A")
        c.eq([e["pointer"] for e in doc.get("errors", [])], ["/horizon_s"], "its pointer")
        check_allowed(c, r, ORIGIN_A, "an invalid job from A")
        # from another origin: the same answers, without a CORS header
        r = d.get(f"/v1/jobs/{job}", headers=bearer({"Origin": OTHER}))
        c.eq(r.status, 200, "the job read from another origin (the server answers; the "
             "browser hides it)")
        c.eq(cors_headers(r), {}, "another origin: no CORS header")
        c.eq(r.header("Vary"), "Origin", "another origin: Vary")
        r = d.get(f"/v1/jobs/{job}", headers=bearer())
        c.eq(cors_headers(r), {}, "no Origin: no CORS header")
        # 429 with Retry-After, readable from A
        seen = None
        for _ in range(80):
            r = d.get("/v1/presets", headers=bearer({"Origin": ORIGIN_A}))
            if r.status == 429:
                seen = r
                break
        c.ok(seen is not None, "the rate limit is reached")
        if seen is not None:
            check_allowed(c, seen, ORIGIN_A, "429 to A")
            c.ok(seen.header("Retry-After") is not None, "429 to A: Retry-After")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # without --cors-origin: nothing
    d = Daemon(exe, ["--workers", "1"])
    try:
        c.ok(d.wait_ready(), "ready (no CORS)")
        r = d.request("OPTIONS", "/v1/jobs", headers={"Origin": ORIGIN_A,
                                                      "Access-Control-Request-Method": "POST"})
        check_problem(c, s, r, 405, "preflight without --cors-origin")
        c.eq(cors_headers(r), {}, "without --cors-origin: no CORS header")
        r = d.get("/v1/presets", headers={"Origin": ORIGIN_A})
        c.eq(r.status, 200, "presets")
        c.eq(cors_headers(r), {}, "without --cors-origin: no CORS header on answers")
        c.eq(r.header("Vary"), None, "without --cors-origin: no Vary")
        c.eq(r.header("X-Content-Type-Options"), "nosniff", "nosniff on API answers")
    finally:
        c.eq(d.stop(), 0, "exit status (no CORS)")
        d.check_logs(c)

    # bad values: usage errors
    for bad in ("127.0.0.1:9", "http://", "http://a/", "http://a/path", "ftp://a", "*",
                "http://a b", "null"):
        p = subprocess.run([exe, "--cors-origin", bad], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, timeout=20 * SLOW)
        c.eq(p.returncode, 2, f"--cors-origin {bad!r}: exit status")
        c.ok(b"--cors-origin" in p.stderr, f"--cors-origin {bad!r}: says which option")


# ------------------------------------------------------------------ page
def group_page(c, exe, cli, root, s):
    page_dir = os.path.join(root, "src", "http", "page")
    tmp = mkdtemp("myoshare-page-")
    tokens = os.path.join(tmp, "tokens")
    write_tokens(tokens)
    have_library = os.path.exists(os.path.join(LIBRARY, "dygraph.min.js"))
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens])
    try:
        c.ok(d.wait_ready_auth(TOKEN), "ready")
        line = listening_line(d)
        c.eq(line.get("asset_dir"), LIBRARY, "start line: the asset directory")
        files = [("/", "index.html", "text/html; charset=utf-8"),
                 ("/index.html", "index.html", "text/html; charset=utf-8"),
                 ("/app.js", "app.js", "text/javascript; charset=utf-8"),
                 ("/app.css", "app.css", "text/css; charset=utf-8"),
                 ("/favicon.svg", "favicon.svg", "image/svg+xml")]
        total = 0
        for url, name, ctype in files:
            r = d.get(url)  # no token: the page holds no data
            c.eq(r.status, 200, f"GET {url} without a token")
            c.eq(r.header("Content-Type"), ctype, f"GET {url}: type")
            with open(os.path.join(page_dir, name), "rb") as f:
                c.ok(r.body == f.read(), f"GET {url}: the bytes of src/http/page/{name}")
            c.eq(r.header("X-Content-Type-Options"), "nosniff", f"GET {url}: nosniff")
            c.eq(r.header("Cross-Origin-Resource-Policy"), "same-origin", f"GET {url}: CORP")
            if url != "/index.html":
                total += len(r.body)
            h = d.request("HEAD", url)
            c.eq((h.status, h.body), (200, b""), f"HEAD {url}")
        r = d.get("/")
        csp = r.header("Content-Security-Policy") or ""
        for part in ("default-src 'none'", "script-src 'self'", "style-src 'self'",
                     "connect-src 'self'", "frame-ancestors 'none'", "base-uri 'none'"):
            c.ok(part in csp, f"CSP has {part}: {csp}")
        c.ok("unsafe" not in csp, f"CSP allows nothing unsafe: {csp}")
        c.eq(r.header("X-Frame-Options"), "DENY", "X-Frame-Options")
        c.eq(r.header("Referrer-Policy"), "no-referrer", "Referrer-Policy")
        c.ok(b'src="/app.js"' in r.body and b"<script>" not in r.body,
             "the page has no inline script")
        c.ok(b" style=" not in r.body and b"<style" not in r.body, "the page has no inline style")
        for name, ctype in (("dygraph.min.js", "text/javascript; charset=utf-8"),
                            ("dygraph.min.css", "text/css; charset=utf-8")):
            r = d.get("/lib/" + name)
            if not have_library:
                c.eq(r.status, 404, f"/lib/{name} without libjs-dygraphs")
                continue
            c.eq(r.status, 200, f"/lib/{name}")
            c.eq(r.header("Content-Type"), ctype, f"/lib/{name}: type")
            with open(os.path.join(LIBRARY, name), "rb") as f:
                c.ok(r.body == f.read(), f"/lib/{name}: the bytes of {LIBRARY}/{name}")
            total += len(r.body)
        c.eq(line.get("page_bytes"), total, "start line: the page's size")
        print(f"the page: {total} bytes", flush=True)
        c.ok(total < 300 * 1024, f"the page with its library is under 300 kB: {total}")
        # the API still needs the token; the page's neighbours are not the page
        r = d.get("/v1/presets")
        check_problem(c, s, r, 401, "the API without a token")
        for url in ("/lib/dygraph.js", "/lib/../app.js", "/app.js/", "/lib/", "/page/app.js"):
            r = d.get(url)
            check_problem(c, s, r, 401, f"GET {url}: not a file of the page (and not open)")
        r = d.request("POST", "/", body=b"{}", headers={"Content-Type": "application/json"})
        c.ok(r.status in (401, 405), f"POST /: {r.status}")
        r = d.request("POST", "/", body=b"{}", headers=bearer({"Content-Type": "application/json"}))
        check_problem(c, s, r, 405, "POST / with a token")
        c.eq(r.header("Allow"), "GET, HEAD", "POST /: Allow")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # an asset directory without the library: the daemon starts and says what is missing
    empty = mkdtemp("myoshare-assets-")
    d = Daemon(exe, ["--workers", "1", "--asset-dir", empty])
    try:
        c.ok(d.wait_ready(), "ready (no library)")
        c.eq(d.get("/").status, 200, "the page without its library")
        check_problem(c, s, d.get("/lib/dygraph.min.js"), 404, "the library that is not there")
        warn = [l for l in d.log_lines() if "charting library is missing" in l.get("msg", "")]
        c.ok(len(warn) == 1 and warn[0].get("asset_dir") == empty and
             warn[0].get("file") == "dygraph.min.js", f"a warning names what is missing: {warn}")
        c.eq(listening_line(d).get("asset_dir"), empty, "start line: the asset directory given")
    finally:
        c.eq(d.stop(), 0, "exit status (no library)")
        d.check_logs(c)
    p = subprocess.run([exe, "--asset-dir", ""], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=20 * SLOW)
    c.eq(p.returncode, 2, "--asset-dir '': a usage error")


# ------------------------------------------------------------------ list
def group_list(c, exe, cli, root, s):
    tmp = mkdtemp("myoshare-list-")
    tokens = os.path.join(tmp, "tokens")
    other = "page-list-other-0b7c2e94d51a"
    with open(tokens, "w") as f:
        f.write(f"{TOKEN}\n{other}\n")
    os.chmod(tokens, 0o600)
    d = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens])
    long_id, mine = None, []
    try:
        c.ok(d.wait_ready_auth(TOKEN), "ready")
        r = d.get("/v1/jobs", headers=bearer())
        c.eq((r.status, r.json()), (200, {"jobs": []}), "no jobs yet")
        for i in range(3):
            r = d.post("/v1/jobs", dict(SMALL, horizon_s=2 + i), headers=bearer())
            c.eq(r.status, 202, f"submit {i}")
            mine.append(r.json()["id"])
        r = d.post("/v1/jobs", SMALL, headers={"Authorization": f"Bearer {other}"})
        theirs = r.json()["id"]
        for j in mine + [theirs]:
            d.wait_final_auth(j, TOKEN if j in mine else other)
        r = d.get("/v1/jobs", headers=bearer())
        c.eq(r.status, 200, "GET /v1/jobs")
        c.eq(r.header("Content-Type"), "application/json", "its type")
        doc = r.json()
        errs = s.errors(doc, "service.schema.json", "job_list")
        c.ok(not errs, f"the list is a job_list (service.schema.json): {errs}")
        c.eq([j["id"] for j in doc["jobs"]], mine[::-1], "the token's jobs, newest first, only")
        c.ok(all(j["status"] == "succeeded" and j["finished_at"] is not None
                 for j in doc["jobs"]), "their final state")
        for j in doc["jobs"]:
            one = d.job_auth(j["id"], TOKEN)
            c.eq([j["status"], j["created_at"], j["started_at"], j["finished_at"]],
                 [one["status"], one["created_at"], one["started_at"], one["finished_at"]],
                 f"the listing agrees with GET /v1/jobs/{j['id']}")
        r = d.get("/v1/jobs", headers={"Authorization": f"Bearer {other}"})
        c.eq([j["id"] for j in r.json()["jobs"]], [theirs], "the other token sees its own only")
        r = d.get("/v1/jobs?limit=2", headers=bearer())
        c.eq([j["id"] for j in r.json()["jobs"]], mine[:0:-1], "?limit=2: the newest two")
        for bad in ("0", "201", "-1", "x", "1.5", ""):
            check_problem(c, s, d.get(f"/v1/jobs?limit={bad}", headers=bearer()), 400,
                          f"?limit={bad}")
        check_problem(c, s, d.get("/v1/jobs"), 401, "GET /v1/jobs without a token")
        h = d.request("HEAD", "/v1/jobs", headers=bearer())
        c.eq((h.status, h.body, h.header("Content-Type")), (200, b"", "application/json"), "HEAD")
        # a running job is listed running (the table's state, not only the store's)
        long_id = d.post("/v1/jobs", LONG, headers=bearer()).json()["id"]
        deadline = time.monotonic() + 60 * SLOW
        st = None
        while time.monotonic() < deadline and st != "running":
            st = d.get("/v1/jobs?limit=1", headers=bearer()).json()["jobs"][0]["status"]
            time.sleep(0.05)
        c.eq(st, "running", "the long job is listed running")
        d.request("DELETE", f"/v1/jobs/{long_id}", headers=bearer())
        d.wait_final_auth(long_id, TOKEN)
        top = d.get("/v1/jobs?limit=1", headers=bearer()).json()["jobs"][0]
        c.eq((top["id"], top["status"]), (long_id, "cancelled"), "... then cancelled")
    finally:
        c.eq(d.stop(), 0, "exit status")
        d.check_logs(c)

    # after a restart on the same store: the list comes from the store
    d2 = Daemon(exe, ["--workers", "1", "--auth-tokens", tokens], data_dir=d.data_dir)
    try:
        c.ok(d2.wait_ready_auth(TOKEN), "ready after the restart")
        r = d2.get("/v1/jobs", headers=bearer())
        c.eq([j["id"] for j in r.json()["jobs"]], [long_id] + mine[::-1],
             "after a restart: the same list, from the store")
    finally:
        c.eq(d2.stop(), 0, "exit status after the restart")
        d2.check_logs(c)


GROUPS = {"cors": group_cors, "page": group_page, "list": group_list}

if __name__ == "__main__":
    sys.exit(main(GROUPS, sys.argv))
