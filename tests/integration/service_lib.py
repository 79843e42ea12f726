"""tests/integration/service_lib.py — a harness for driving myoshared over real HTTP.

Starts the daemon on 127.0.0.1 port 0 with --port-file (never a fixed port), talks to it with
http.client and raw sockets, validates documents against api/schemas with jsonschema, and
checks the daemon's stderr: every line a JSON object with ts/level/msg, no request body logged,
no sanitizer report. Standard library only, plus Debian's python3-jsonschema (run with
/usr/bin/python3); without jsonschema the schema checks are skipped, nothing else.
"""
import http.client
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:  # pragma: no cover - Debian's python3 has it
    jsonschema = None

SMALL = {"preset": "elbow-flexors", "objective": {"kind": "activation"}, "horizon_s": 5,
         "discretization": {"intervals": 50}}
# Under ASan+UBSan everything is slower; the timeouts below scale with this.
SLOW = float(os.environ.get("MYO_TEST_SLOW", "1"))

# A "long job": one that runs for seconds, so that a test can see it queued and running, stream
# it, cancel it or kill its worker. In the plain build 1000 intervals take ~5 s (712
# iterations; docs/performance.md); under ASan (SLOW > 1) the same job took 30-60 s and the
# tests waited for it many times over, so there it has 300 intervals (175 iterations, 7-9x
# cheaper), about as long in wall time as the plain build's. It has the largest time limit, so that only the tests that set
# their own (dict(LONG, solver=...)) see one: under ASan on a loaded machine the default 60 s
# was reached.
LONG = {"preset": "elbow-flexors", "objective": {"kind": "fatigue"}, "horizon_s": 20,
        "discretization": {"intervals": 1000 if SLOW == 1 else 300},
        "solver": {"time_limit_s": 600}}

_tmpdirs = []


def mkdtemp(prefix):
    """A temporary directory, removed at the end unless a check failed (then its path, with
    the daemon's stderr log in it, is printed)."""
    d = tempfile.mkdtemp(prefix=prefix)
    _tmpdirs.append(d)
    return d


class Checks:
    """Counts checks; prints failures as they happen."""

    def __init__(self, name):
        self.name = name
        self.passed = 0
        self.failed = 0

    def ok(self, cond, what):
        if cond:
            self.passed += 1
        else:
            self.failed += 1
            print(f"FAIL [{self.name}] {what}", flush=True)
        return bool(cond)

    def eq(self, got, want, what):
        return self.ok(got == want, f"{what}: got {got!r}, want {want!r}")

    def finish(self):
        print(f"{self.passed} passed, {self.failed} failed", flush=True)
        return 0 if self.failed == 0 else 1


class Schemas:
    def __init__(self, root):
        self.dir = os.path.join(root, "api", "schemas")
        self.docs = {}
        store = {}
        for f in os.listdir(self.dir):
            if f.endswith(".schema.json"):
                path = os.path.join(self.dir, f)
                with open(path, encoding="utf-8") as fh:
                    doc = json.load(fh)
                # a urn $id would become the base of the document's own "#/$defs/..." refs,
                # and urljoin() cannot join a fragment to a urn: the legacy RefResolver then
                # looks for it in the referring file (sweep-summary's rows from service)
                doc.pop("$id", None)
                self.docs[f] = doc
                store["file://" + path] = doc
        self.store = store

    def errors(self, instance, file, pointer=None):
        """Validation errors of instance against file (and a $defs entry), as strings."""
        if jsonschema is None:
            return []
        doc = self.docs[file]
        base = "file://" + os.path.join(self.dir, file)
        schema = {"$ref": f"{base}#/$defs/{pointer}"} if pointer else {"$ref": base}
        resolver = jsonschema.RefResolver(base_uri=base, referrer=doc, store=self.store)
        v = Draft202012Validator(schema, resolver=resolver,
                                 format_checker=Draft202012Validator.FORMAT_CHECKER)
        return [f"{'/'.join(str(p) for p in e.absolute_path)}: {e.message[:300]}"
                for e in v.iter_errors(instance)]


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers
        self.body = body

    def header(self, name):
        for k, v in self.headers:
            if k.lower() == name.lower():
                return v
        return None

    def json(self):
        return json.loads(self.body)


class Daemon:
    def __init__(self, exe, args=(), name="daemon", env=None, data_dir=None, preexec_fn=None):
        self.tmp = mkdtemp("myoshared-test-")
        self.port_file = os.path.join(self.tmp, "port")
        self.log_path = os.path.join(self.tmp, "stderr.log")
        self.log = open(self.log_path, "wb")
        args = list(args)
        # the harness polls far faster than a client should (every 20 ms, from many threads):
        # no per-client rate or stream limit unless a test asks for one (test_access.py does)
        for flag in ("--rate-limit", "--max-streams-per-client"):
            if flag not in args:
                args += [flag, "0"]
        # every daemon gets its own job store unless the test names one (to restart on it)
        self.data_dir = data_dir or os.path.join(self.tmp, "data")
        cmd = [exe, "--listen", "127.0.0.1:0", "--port-file", self.port_file,
               "--data-dir", self.data_dir] + args
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self.log,
                                     env=env if env is not None else os.environ.copy(),
                                     preexec_fn=preexec_fn)
        self.port = None
        deadline = time.monotonic() + 20 * SLOW
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"myoshared exited with {self.proc.returncode}:\n"
                                   + self.log_text())
            try:
                with open(self.port_file) as f:
                    text = f.read()
                if text.endswith("\n"):
                    self.port = int(text)
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.02)
        if self.port is None:
            self.kill()
            raise RuntimeError("no port file:\n" + self.log_text())

    def wait_ready(self, timeout=20):
        deadline = time.monotonic() + timeout * SLOW
        while time.monotonic() < deadline:
            try:
                if self.get("/readyz").status == 200:
                    return True
            except OSError:
                pass
            time.sleep(0.02)
        return False

    # ---- with a bearer token (test_access.py) ----
    def wait_ready_auth(self, token, timeout=20):
        deadline = time.monotonic() + timeout * SLOW
        while time.monotonic() < deadline:
            try:
                if self.get("/readyz", headers={"Authorization": f"Bearer {token}"}).status == 200:
                    return True
            except OSError:
                pass
            time.sleep(0.02)
        return False

    def job_auth(self, job_id, token):
        r = self.get(f"/v1/jobs/{job_id}", headers={"Authorization": f"Bearer {token}"})
        return r.json() if r.status == 200 else None

    def wait_final_auth(self, job_id, token, timeout=120):
        deadline = time.monotonic() + timeout * SLOW
        doc = None
        while time.monotonic() < deadline:
            doc = self.job_auth(job_id, token)
            if doc is not None and doc["status"] in ("succeeded", "failed", "cancelled"):
                return doc
            time.sleep(0.05)
        return doc

    # ---- HTTP ----
    def conn(self, timeout=60):
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout * SLOW)

    def request(self, method, path, body=None, headers=None, timeout=60):
        c = self.conn(timeout)
        try:
            if isinstance(body, (dict, list)):
                body = json.dumps(body)
            if isinstance(body, str):
                body = body.encode()
            c.request(method, path, body=body, headers=headers or {})
            r = c.getresponse()
            data = r.read()
            return Response(r.status, r.getheaders(), data)
        finally:
            c.close()

    def get(self, path, headers=None, timeout=60):
        return self.request("GET", path, headers=headers, timeout=timeout)

    def post(self, path, body, headers=None):
        return self.request("POST", path, body=body, headers=headers)

    def submit(self, job):
        r = self.post("/v1/jobs", job)
        if r.status != 202:
            raise RuntimeError(f"submit: {r.status} {r.body[:300]!r}")
        return r.json()["id"]

    def job(self, job_id):
        r = self.get(f"/v1/jobs/{job_id}")
        return r.json() if r.status == 200 else None

    def wait_status(self, job_id, statuses, timeout=60):
        deadline = time.monotonic() + timeout * SLOW
        doc = None
        while time.monotonic() < deadline:
            doc = self.job(job_id)
            if doc is not None and doc["status"] in statuses:
                return doc
            time.sleep(0.02)
        return doc

    def wait_final(self, job_id, timeout=120):
        return self.wait_status(job_id, ("succeeded", "failed", "cancelled"), timeout)

    def raw(self, data, timeout=10):
        """Sends raw bytes, returns (status, body bytes) of the first response."""
        s = socket.create_connection(("127.0.0.1", self.port), timeout=timeout * SLOW)
        try:
            s.sendall(data)
            buf = b""
            while b"\r\n\r\n" not in buf:
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
            head, _, rest = buf.partition(b"\r\n\r\n")
            lines = head.decode("latin-1").split("\r\n")
            status = int(lines[0].split()[1]) if lines and len(lines[0].split()) > 1 else 0
            length = None
            for line in lines[1:]:
                k, _, v = line.partition(":")
                if k.strip().lower() == "content-length":
                    length = int(v.strip())
            while length is not None and len(rest) < length:
                chunk = s.recv(65536)
                if not chunk:
                    break
                rest += chunk
            return status, rest[:length] if length is not None else rest
        finally:
            s.close()

    def metrics(self):
        r = self.get("/metrics")
        out = {}
        for line in r.body.decode().splitlines():
            if not line or line.startswith("#"):
                continue
            name, _, value = line.rpartition(" ")
            out[name] = float(value)
        return out

    def wait_for(self, check, timeout=20):
        """Polls check() until it is true or the (SLOW-scaled) timeout; returns its last value."""
        deadline = time.monotonic() + timeout * SLOW
        got = check()
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
            got = check()
        return got

    def wait_metric(self, name, want, timeout=20):
        deadline = time.monotonic() + timeout * SLOW
        got = None
        while time.monotonic() < deadline:
            got = self.metrics().get(name)
            if got == want:
                return got
            time.sleep(0.05)
        return got

    # ---- streams ----
    def stream(self, path, headers=None, method="GET", body=None, timeout=120):
        """Opens a stream; returns (connection, response)."""
        c = self.conn(timeout)
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
        c.request(method, path, body=body, headers=headers or {})
        return c, c.getresponse()

    def ndjson(self, path, headers=None, method="GET", body=None, timeout=120,
               heartbeats=False):
        """Reads a whole NDJSON stream: (status, headers, [objects]), without the heartbeat
        lines unless heartbeats is true."""
        c, r = self.stream(path, headers, method, body, timeout)
        try:
            items = [json.loads(line) for line in r.read().decode().splitlines() if line]
            if not heartbeats:
                items = [i for i in items if i.get("type") != "heartbeat"]
            return r.status, r.getheaders(), items
        finally:
            c.close()

    def sse(self, path, headers=None, method="GET", body=None, timeout=120):
        """Reads a whole SSE stream: (status, [(id, event, data object)], comment count)."""
        h = {"Accept": "text/event-stream"}
        h.update(headers or {})
        c, r = self.stream(path, h, method, body, timeout)
        try:
            text = r.read().decode()
        finally:
            c.close()
        return (r.status, r.getheader("Content-Type"),) + parse_sse(text)

    # ---- process ----
    def signal(self, sig):
        self.proc.send_signal(sig)

    def wait_exit(self, timeout=60):
        try:
            return self.proc.wait(timeout * SLOW)
        except subprocess.TimeoutExpired:
            return None

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def stop(self):
        """SIGTERM and wait; returns the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        rc = self.wait_exit(60)
        if rc is None:
            self.kill()
        self.log.close()
        return rc

    def log_text(self):
        if not self.log.closed:
            self.log.flush()
        with open(self.log_path, "rb") as f:
            return f.read().decode("utf-8", "replace")

    def log_lines(self):
        out = []
        for line in self.log_text().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                out.append({"_raw": line})
        return out

    def worker_pid(self, job_id, timeout=20):
        """The pid of the worker running job_id, from the "job started" log line."""
        deadline = time.monotonic() + timeout * SLOW
        while time.monotonic() < deadline:
            for line in self.log_lines():
                if line.get("msg") == "job started" and line.get("job") == job_id:
                    return line["worker_pid"]
            time.sleep(0.02)
        return None

    def check_logs(self, checks, forbidden=("elbow-flexors",)):
        """Every stderr line is a JSON object with ts, level and msg; no request body
        text; no sanitizer report."""
        text = self.log_text()
        bad = [l for l in self.log_lines() if "_raw" in l or not {"ts", "level", "msg"} <= set(l)]
        checks.ok(not bad, f"log lines that are not JSON objects with ts/level/msg: {bad[:3]}")
        for word in forbidden:
            checks.ok(word not in text, f"the log contains request text {word!r}")
        for marker in ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:"):
            checks.ok(marker not in text, f"sanitizer report in the log: {marker}")


def parse_sse(text):
    """SSE text -> ([(id, event, data object)], number of comment lines)."""
    events, comments = [], 0
    for block in text.split("\n\n"):
        if not block.strip():
            continue
        ev_id = ev_name = None
        data = []
        for line in block.split("\n"):
            if line.startswith(":"):
                comments += 1
            elif line.startswith("id: "):
                ev_id = line[4:]
            elif line.startswith("event: "):
                ev_name = line[7:]
            elif line.startswith("data: "):
                data.append(line[6:])
        if data:
            events.append((ev_id, ev_name, json.loads("\n".join(data))))
    return events, comments


def check_problem(c, schemas, r, status, what):
    """r is an RFC 9457 problem document of this status, valid against problem.schema.json;
    returns it ({} when the body is not JSON)."""
    c.eq(r.status, status, f"{what}: status")
    c.eq(r.header("Content-Type"), "application/problem+json", f"{what}: content type")
    try:
        doc = r.json()
    except ValueError:
        c.ok(False, f"{what}: body is not JSON: {r.body[:200]!r}")
        return {}
    c.eq(doc.get("status"), status, f"{what}: problem status member")
    errs = schemas.errors(doc, "problem.schema.json")
    c.ok(not errs, f"{what}: problem document fails problem.schema.json: {errs}")
    return doc


def strip_wall_time(result):
    r = json.loads(json.dumps(result))
    r["solver"].pop("wall_time_s", None)
    r["solver"].pop("eval_time_s", None)
    return r


def close(a, b, rtol=0.0, atol=0.0, path=""):
    """None when a and b agree: the same structure, strings, integers and booleans equal,
    numbers within rtol/atol (default: exactly equal); else the JSON pointer of the first
    difference, for the failure message. Solves are reproducible to the last bit because
    both programs run SCOTCH with one thread (myoshare/solve.h)."""
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or \
            isinstance(a, str) or isinstance(b, str):
        return None if a == b and type(a) is type(b) else path or "/"
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return (path or "/") + f" (keys {sorted(set(a) ^ set(b))})"
        for k in a:
            d = close(a[k], b[k], rtol, atol, f"{path}/{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return (path or "/") + f" (length {len(a)} vs {len(b)})"
        for i, (x, y) in enumerate(zip(a, b)):
            d = close(x, y, rtol, atol, f"{path}/{i}")
            if d:
                return d
        return None
    if isinstance(a, int) and isinstance(b, int):
        return None if a == b else path
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return None if abs(a - b) <= atol + rtol * max(abs(a), abs(b)) else \
            f"{path} ({a!r} vs {b!r})"
    return path or "/"


def cli_result(myoshare, request, tmpdir):
    path = os.path.join(tmpdir, "request.json")
    with open(path, "w") as f:
        json.dump(request, f)
    out = subprocess.run([myoshare, "solve", path], capture_output=True, check=True)
    return json.loads(out.stdout)


def parallel(fn, args):
    """Runs fn(arg) for every arg in its own thread; returns the results in order."""
    results = [None] * len(args)
    errors = []

    def run(i, a):
        try:
            results[i] = fn(a)
        except Exception as e:  # reported by the caller
            errors.append(e)

    threads = [threading.Thread(target=run, args=(i, a)) for i, a in enumerate(args)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return results


def main(groups, argv):
    """service_*.py GROUP MYOSHARED MYOSHARE SOURCE_ROOT"""
    if len(argv) != 5 or argv[1] not in groups:
        print(f"usage: {argv[0]} {{{','.join(groups)}}} MYOSHARED MYOSHARE SOURCE_ROOT",
              file=sys.stderr)
        return 99
    name, exe, cli, root = argv[1:]
    checks = Checks(name)
    schemas = Schemas(root)
    try:
        groups[name](checks, exe, cli, root, schemas)
    except Exception as e:  # a crash of the test is a failure, with its traceback
        import traceback
        traceback.print_exc()
        checks.ok(False, f"exception: {e!r}")
    for d in _tmpdirs:
        if checks.failed:
            print(f"kept {d}", flush=True)
        else:
            shutil.rmtree(d, ignore_errors=True)
    return checks.finish()
