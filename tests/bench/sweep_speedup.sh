#!/bin/bash
# tests/bench/sweep_speedup.sh — `myoshare sweep` of tests/bench/sweep20.json (the paper
# scenario, 20 variants) with --jobs 1 and --jobs 2, alternated REPS times, and the ratio of the
# wall times (issue #19 asks at most 0.55 on 2 workers). Prints one line per run: jobs, wall,
# user and system time of the whole process tree (/usr/bin/time), the sum of the variants'
# solver wall times, and the load average when the run started; then the medians, and the
# ratio two free cores would give these variants (their --jobs 1 solve times, scheduled as
# myoshare schedules them).
#
# usage: sweep_speedup.sh MYOSHARE SOURCE_ROOT [REPS]   (docs/performance.md, "Sweeps")
set -u
myoshare=$1
root=$2
reps=${3:-3}
sweep=$root/tests/bench/sweep20.json
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in $(seq 1 "$reps"); do
    for j in 1 2; do
        load=$(cut -d' ' -f1 /proc/loadavg)
        /usr/bin/time -f '%e %U %S' -o "$tmp/time" "$myoshare" sweep "$sweep" --jobs "$j" >"$tmp/out" || exit 1
        read -r wall user sys <"$tmp/time"
        solve=$(/usr/bin/python3 -c 'import json,sys; r=json.load(open(sys.argv[1]))["rows"]; assert len(r)==20 and all(x["status"]=="optimal" for x in r); print("%.2f" % sum(x["wall_time_s"] for x in r))' "$tmp/out") || exit 1
        echo "jobs $j  wall $wall s  user $user s  sys $sys s  sum of solves $solve s  load $load"
        echo "$j $wall" >>"$tmp/all"
        [ "$j" -eq 1 ] && cp "$tmp/out" "$tmp/jobs1-$r.json"
    done
done
/usr/bin/python3 - "$tmp/all" "$tmp"/jobs1-*.json <<'PY'
import heapq, json, statistics, sys
runs = {}
for line in open(sys.argv[1]):
    j, w = line.split()
    runs.setdefault(j, []).append(float(w))
m1, m2 = statistics.median(runs["1"]), statistics.median(runs["2"])
print(f"median wall: jobs 1 {m1:.2f} s, jobs 2 {m2:.2f} s, ratio {m2 / m1:.3f}")
# the best 2 workers can do with these variants: each started in order on the first free
# worker, as myoshare does, with the solve times of the --jobs 1 runs (two free cores assumed)
for f in sys.argv[2:]:
    t = [r["wall_time_s"] for r in json.load(open(f))["rows"]]
    free = [0.0, 0.0]
    for x in t:
        heapq.heapreplace(free, free[0] + x)
    print(f"schedule bound ({f.rsplit('/', 1)[-1]}): makespan {max(free):.2f} s of {sum(t):.2f} s, "
          f"ratio {max(free) / sum(t):.3f}")
PY
