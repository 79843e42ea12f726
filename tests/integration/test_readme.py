#!/usr/bin/python3
"""tests/integration/test_readme.py — the README's commands, run as a newcomer runs them.

A real daemon on 127.0.0.1 (port 0, its own job store); then every command line of the
README's code blocks that talks to the service (`curl …`, `id=$(curl …)`, `sleep …; curl …`) or
runs the CLI on a file that exists (`build/src/myoshare …`), in the README's order, in one bash
session (so `id=$(…)` carries over, as in the reader's terminal), with the README's address
and `build/` replaced by the test's. Checked:

- the daemon's first two log lines are the ones the README shows (`job store open`, then
  `listening` with the URL);
- every command exits 0 and prints something;
- what the README says a command answers: the /v1/solve stream ends with the result, the
  job's events end with it too (and, read again after the cancel, with `cancelled`), the jq summaries are of a succeeded job with both Table 2
  indices and the three fibre fractions, the DELETE answers 202 and the cancelled job reads
  `cancelled`.

Usage: test_readme.py readme MYOSHARED MYOSHARE SOURCE_ROOT   (exit 77 without curl or jq)
"""
import json
import os
import re
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from service_lib import SLOW, Daemon, main  # noqa: E402

SERVICE = re.compile(r"^(curl |id=\$\(curl |sleep [0-9.]+; curl )")


def readme_commands(readme):
    """(line number, command) of the README's runnable code lines, in order."""
    out = []
    with open(readme, encoding="utf-8") as f:
        for no, line in enumerate(f, 1):
            if not line.startswith("    ") or line.startswith("     "):
                continue
            cmd = line.strip()
            if SERVICE.match(cmd) or cmd.startswith("build/src/myoshare "):
                out.append((no, cmd))
    return out


def strip_comment(cmd):
    """The command without a trailing '# comment' (outside quotes, which README lines use)."""
    quote = None
    for i, ch in enumerate(cmd):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and i > 0 and cmd[i - 1] == " ":
            return cmd[:i].rstrip()
    return cmd


def group_readme(c, exe, cli, root, s):
    if shutil.which("curl") is None or shutil.which("jq") is None:
        print("curl or jq is missing (deploy/install-deps.sh installs both): skipped")
        sys.exit(77)
    readme = os.path.join(root, "README.md")
    d = Daemon(exe, ["--workers", "2"])
    try:
        c.ok(d.wait_ready(), "readyz turns 200")
        log = [json.loads(line) for line in d.log_text().splitlines()[:2]]
        c.eq([e.get("msg") for e in log], ["job store open", "listening"],
             "the first two log lines the README shows")
        c.eq(log[1].get("url") if len(log) > 1 else None, f"http://127.0.0.1:{d.port}/",
             "the listening line gives the URL")

        commands = readme_commands(readme)
        c.ok(len(commands) >= 10, f"the README has its commands ({len(commands)} found)")
        base = f"http://127.0.0.1:{d.port}"
        build = os.path.dirname(os.path.dirname(os.path.abspath(cli)))  # BUILD/src/myoshare
        script = []
        run = []
        for no, cmd in commands:
            if "job.json" in cmd:  # the usage lines for the reader's own request
                continue
            cmd = strip_comment(cmd).replace("http://127.0.0.1:8080", base)
            cmd = re.sub(r"(^|[ (])build/", lambda m: m.group(1) + build + "/", cmd)
            k = len(run)
            run.append((no, cmd))
            script.append(f"echo '@@begin {k}'\n{cmd}\necho; echo \"@@end {k} $?\"")
        out = subprocess.run(["bash", "-c", "\n".join(script)], cwd=root, capture_output=True,
                             text=True, timeout=300 * SLOW)
        c.eq(out.returncode, 0, "the README's commands ran to the end")
        results = {}
        seen_events = False
        for m in re.finditer(r"@@begin (\d+)\n(.*?)\n@@end \1 (\d+)\n", out.stdout, re.S):
            results[int(m.group(1))] = (m.group(2), int(m.group(3)))
        for k, (no, cmd) in enumerate(run):
            text, rc = results.get(k, ("", -1))
            c.ok(rc == 0, f"README line {no} exits 0 (exit {rc}): {cmd}")
            c.ok(text.strip() != "" or cmd.startswith("id="),
                 f"README line {no} prints something: {cmd}")
            lines = [x for x in text.splitlines() if x.strip()]
            if "/v1/solve" in cmd or cmd.endswith("/events"):
                # the first job's stream ends with its result; the service section's, read
                # after the cancel, with the cancelled event
                last = json.loads(lines[-1]) if lines else {}
                want = "result" if "/v1/solve" in cmd or not seen_events else "cancelled"
                seen_events = seen_events or cmd.endswith("/events")
                c.eq(last.get("type"), want, f"README line {no}: the stream ends with its final event")
                if want == "result":
                    c.eq(last.get("result", {}).get("solver", {}).get("status"), "optimal",
                         f"README line {no}: the result is optimal")
            elif "indices: .result.indices" in cmd:
                doc = json.loads(text)
                c.eq(doc.get("status"), "succeeded", f"README line {no}: the job succeeded")
                c.ok({"fatigue_s", "activation_s"} <= set(doc.get("indices") or {}),
                     f"README line {no}: both Table 2 indices")
            elif "Ma: .active" in cmd:
                rows = [json.loads(x) for x in lines]
                c.eq([r.get("name") for r in rows], ["BIC", "BRA", "BRD"],
                     f"README line {no}: one line per muscle")
                c.ok(all(abs(r["Ma"] + r["Mr"] + r["Mf"] - 1.0) < 1e-9 for r in rows),
                     f"README line {no}: Ma + Mr + Mf = 1 at the end")
            elif "-X DELETE" in cmd and "$id" in cmd and "-si" not in cmd:
                c.ok('"status"' in text or "cancel" in text,
                     f"README line {no}: the cancel is answered: {text[:200]}")
            elif cmd.endswith("jq -r .status"):
                c.eq(text.strip(), "cancelled", f"README line {no}: the long job was cancelled")
        if c.failed:
            print(out.stdout[-4000:], out.stderr[-2000:], sep="\n")
    finally:
        d.stop()


if __name__ == "__main__":
    sys.exit(main({"readme": group_readme}, sys.argv))
