#!/bin/bash
# tests/bench/service.sh — load benchmark of myoshared on 127.0.0.1 (meson benchmark 'service').
#
# usage: tests/bench/service.sh MYOSHARED MYOSHARE SOURCE_ROOT [SECONDS]
#
# Measures, each phase bounded by SECONDS (default 10) and every daemon on port 0:
#   1. GET /v1/jobs/{id} and GET /livez: requests/s and latency percentiles with 64
#      connections (wrk, 2 threads), on an idle daemon;
#   2. GET /livez the same way while both workers are solving (the target: p99 under 5 ms),
#      and with one connection (what a health checker sees);
#   3. jobs/s for small solves (SMALL below) with 1 and with 2 workers: 2 clients per worker
#      submit and wait in a loop (target: 2 workers at least 1.8x one);
#   4. the paper's fatigue job (api/examples/paper-fatigue.json): `myoshare solve` against
#      POST /v1/solve on an idle daemon, median of 3 (target: the service adds under 10%).
# Ends with a summary table; exits 1 when a request failed (the targets are reported, not
# enforced: they depend on the machine). Needs wrk (Debian: apt-get install wrk).
set -u
exe=${1:?usage: service.sh MYOSHARED MYOSHARE SOURCE_ROOT [SECONDS]}
cli=${2:?}
root=${3:?}
secs=${4:-10}
py=/usr/bin/python3
command -v wrk >/dev/null 2>&1 || { echo "wrk is not installed (apt-get install wrk): skipping"; exit 77; }
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT
errors=0

SMALL='{"preset":"elbow-flexors","objective":{"kind":"activation"},"horizon_s":5,"discretization":{"intervals":50}}'
# feasible (the preset holds ~24.5 s; a longer horizon is answered infeasible in ~1 s) and
# long enough to keep both workers busy through phase 2: ~250 s at 3000 intervals (it stops
# at its 60 s time limit)
LONG='{"preset":"elbow-flexors","objective":{"kind":"fatigue"},"horizon_s":20,"discretization":{"intervals":3000}}'

# start_daemon NAME ARGS... : sets $port
start_daemon() {
    local name=$1
    shift
    rm -f "$tmp/$name.port"
    "$exe" --listen 127.0.0.1:0 --port-file "$tmp/$name.port" --data-dir "$tmp/$name.data" \
        --log-level warn --queue-size 1000 --rate-limit 0 \
        "$@" 2>"$tmp/$name.log" &
    pids+=($!)
    for _ in $(seq 200); do [ -s "$tmp/$name.port" ] && break; sleep 0.05; done
    port=$(cat "$tmp/$name.port")
    for _ in $(seq 200); do
        curl -sf "http://127.0.0.1:$port/readyz" >/dev/null && return 0
        sleep 0.05
    done
    echo "daemon $name did not become ready" >&2
    cat "$tmp/$name.log" >&2
    exit 99
}
stop_daemon() { kill "${pids[-1]}" 2>/dev/null; wait "${pids[-1]}" 2>/dev/null; unset 'pids[-1]'; }

submit() { curl -sf -X POST -H "Content-Type: application/json" --data-binary "$1" "http://127.0.0.1:$port/v1/jobs" | sed 's/.*"id":"\([0-9a-f]*\)".*/\1/'; }

# wrk_run LABEL URL [CONNECTIONS] : prints one result line, records it in $tmp/summary
wrk_run() {
    local label=$1 url=$2 conns=${3:-64}
    local threads=$((conns < 2 ? 1 : 2))
    wrk -t"$threads" -c"$conns" -d"${secs}s" --latency "$url" >"$tmp/wrk.out" 2>&1
    "$py" - "$label" "$tmp/wrk.out" >>"$tmp/summary" <<'PY'
import re, sys
label, path = sys.argv[1], sys.argv[2]
text = open(path).read()
def ms(v):
    m = re.match(r"([\d.]+)(us|ms|s)", v)
    x = float(m.group(1))
    return x / 1000 if m.group(2) == "us" else x * 1000 if m.group(2) == "s" else x
pct = {p: ms(v) for p, v in re.findall(r"^\s+(50|75|90|99)%\s+(\S+)", text, re.M)}
rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
total = int(re.search(r"(\d+) requests in", text).group(1))
non2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", text)
sock = re.search(r"Socket errors: (.*)", text)
bad = (int(non2xx.group(1)) if non2xx else 0)
if sock:
    bad += sum(int(n) for n in re.findall(r"\d+", sock.group(1)))
print(f"{label:<44} {rps:>10.0f} req/s  p50 {pct['50']:7.3f}  p90 {pct['90']:7.3f}  "
      f"p99 {pct['99']:7.3f} ms  {total} requests, {bad} errors")
PY
    tail -1 "$tmp/summary"
    grep -q " 0 errors$" <(tail -1 "$tmp/summary") || errors=1
}

load=$(cut -d' ' -f1 /proc/loadavg)
echo "== myoshared load benchmark: $(nproc) cores, ${secs} s per phase, 64 connections, load $load"
"$py" -c "import sys; sys.exit(0 if $load < 0.5 else 1)" ||
    echo "WARNING: the machine is busy (load average $load): these numbers will be low"
: >"$tmp/summary"

# 1. idle daemon, 2 workers
start_daemon idle --workers 2
id=$(submit "$SMALL")
for _ in $(seq 100); do
    curl -sf "http://127.0.0.1:$port/v1/jobs/$id" | grep -q '"status":"succeeded"' && break
    sleep 0.05
done
size=$(curl -sf "http://127.0.0.1:$port/v1/jobs/$id" | wc -c)
wrk_run "GET /v1/jobs/{id} (${size} B), idle" "http://127.0.0.1:$port/v1/jobs/$id"
wrk_run "GET /livez, idle" "http://127.0.0.1:$port/livez"

# 2. /livez while both workers solve long jobs
for _ in 1 2 3 4; do submit "$LONG" >/dev/null; done
sleep 0.5
busy=$(curl -sf "http://127.0.0.1:$port/metrics" | sed -n 's/^myoshare_workers_busy //p')
wrk_run "GET /livez, $busy workers solving" "http://127.0.0.1:$port/livez"
# what a health checker sees: one connection, one request at a time
wrk_run "GET /livez, 1 connection, $busy solving" "http://127.0.0.1:$port/livez" 1
busy_after=$(curl -sf "http://127.0.0.1:$port/metrics" | sed -n 's/^myoshare_workers_busy //p')
[ "$busy_after" = 2 ] || echo "note: only $busy_after workers were still busy at the end"
stop_daemon

# 3. jobs/s for small solves, 1 and 2 workers
jobs_per_s() { # WORKERS -> prints jobs/s
    start_daemon "w$1" --workers "$1"
    "$py" - "$port" "$((2 * $1))" "$secs" "$SMALL" <<'PY'
import http.client, json, sys, threading, time
port, clients, secs, body = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
done, failed = [0], [0]
stop = time.monotonic() + secs
def client():
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    while time.monotonic() < stop:
        c.request("POST", "/v1/solve", body=body)
        r = c.getresponse()
        last = r.read().decode().rstrip("\n").rsplit("\n", 1)[-1]
        ok = r.status == 200 and json.loads(last).get("type") == "result"
        done[0] += ok
        failed[0] += not ok
t0 = time.monotonic()
ts = [threading.Thread(target=client) for _ in range(clients)]
for t in ts: t.start()
for t in ts: t.join()
dt = time.monotonic() - t0
print(f"{done[0] / dt:.1f} {done[0]} {failed[0]}")
PY
    stop_daemon
}
read -r jps1 n1 f1 < <(jobs_per_s 1)
read -r jps2 n2 f2 < <(jobs_per_s 2)
ratio=$("$py" -c "print(f'{$jps2 / $jps1:.2f}')")
printf '%-44s %10s jobs/s  (%d jobs, %d failed)\n' "small solves, 1 worker" "$jps1" "$n1" "$f1" | tee -a "$tmp/summary"
printf '%-44s %10s jobs/s  (%d jobs, %d failed)  %sx one worker\n' "small solves, 2 workers" "$jps2" "$n2" "$f2" "$ratio" | tee -a "$tmp/summary"
[ "$f1" = 0 ] && [ "$f2" = 0 ] || errors=1

# 4. the paper's fatigue job: CLI against the daemon
paper=$root/api/examples/paper-fatigue.json
median() { sort -n | sed -n '2p'; }
cli_t=$(for _ in 1 2 3; do
    s=$(date +%s.%N); "$cli" solve "$paper" >/dev/null; e=$(date +%s.%N)
    "$py" -c "print($e - $s)"
done | median)
start_daemon paper --workers 1
svc_t=$(for _ in 1 2 3; do
    s=$(date +%s.%N)
    curl -sf -N -X POST -H "Content-Type: application/json" --data-binary @"$paper" "http://127.0.0.1:$port/v1/solve" | tail -1 | grep -q '"type":"result"' || echo "paper job failed" >&2
    e=$(date +%s.%N)
    "$py" -c "print($e - $s)"
done | median)
stop_daemon
overhead=$("$py" -c "print(f'{100 * ($svc_t - $cli_t) / $cli_t:+.1f}')")
printf '%-44s %10.3f s    POST /v1/solve %.3f s  (%s%%)\n' "paper fatigue job, myoshare solve" "$cli_t" "$svc_t" "$overhead" | tee -a "$tmp/summary"

echo
echo "== summary ($(date -u +%Y-%m-%dT%H:%MZ), $(uname -m), $(nproc) cores, load before $load, after $(cut -d' ' -f1 /proc/loadavg))"
cat "$tmp/summary"
echo "targets: zero errors; /livez p99 < 5 ms while both workers solve; 2 workers >= 1.8x the"
echo "jobs/s of one; the service adds < 10% to the paper job's time"
exit $errors
