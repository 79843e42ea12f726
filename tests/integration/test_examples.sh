#!/bin/bash
# tests/integration/test_examples.sh — `myoshare solve` on every api/examples/*.json: exit 0,
# one JSON line on stdout that passes result.schema.json and is self-consistent; and
# `myoshare sweep` on every api/examples/sweeps/*.json: a summary that passes
# sweep-summary.schema.json with one row per variant, each variant's result passing
# result.schema.json and agreeing with its row (suite 'integration'; the solves take a while).
#
# usage: test_examples.sh MYOSHARE SOURCE_ROOT
set -u
myoshare=$1
root=$2
py=/usr/bin/python3
if ! [ -x "$py" ] || ! "$py" -c 'import jsonschema' 2>/dev/null; then
    echo "python3-jsonschema is missing: skipping"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0
fail=0
for f in "$root"/api/examples/*.json; do
    n=$(basename "$f")
    start=$(date +%s%N)
    "$myoshare" solve "$f" --progress >"$tmp/out" 2>"$tmp/err"
    rc=$?
    ms=$((($(date +%s%N) - start) / 1000000))
    if [ $rc -ne 0 ]; then
        echo "FAIL $n: exit $rc"; sed 's/^/    /' "$tmp/err" | tail -5; fail=$((fail + 1)); continue
    fi
    if [ "$(wc -l <"$tmp/out")" -ne 1 ]; then
        echo "FAIL $n: the result is not one line"; fail=$((fail + 1)); continue
    fi
    if ! "$py" "$root/tests/schema/validate.py" --instance "$root/api/schemas/result.schema.json" "$tmp/out"; then
        echo "FAIL $n: the result fails result.schema.json"; fail=$((fail + 1)); continue
    fi
    # progress lines are JSON; array lengths agree; names follow the request
    if ! "$py" - "$f" "$tmp/out" "$tmp/err" <<'PY'
import json, sys
req = json.load(open(sys.argv[1]))
res = json.load(open(sys.argv[2]))
for line in open(sys.argv[3]):
    line = line.strip()
    if line.startswith("{"):
        p = json.loads(line)
        assert {"iteration", "pass", "objective", "inf_pr", "inf_du", "elapsed_s"} <= set(p), p
n = len(res["time_s"])
assert n >= 2, "fewer than 2 samples"
assert len(res["moment_residual_nm"]) == n
names = [m["name"] for m in req["muscles"]] if "muscles" in req else None
if names is not None:
    assert [m["name"] for m in res["muscles"]] == names, "muscle names differ from the request"
for m in res["muscles"]:
    for k in ("excitation", "active", "resting", "fatigued", "activation", "force_n"):
        assert len(m[k]) == n, f"{m['name']}.{k} has {len(m[k])} samples, time_s {n}"
end = req["horizon_s"]
if req["objective"]["kind"] == "endurance" and res["endurance_s"] is not None:
    end = res["endurance_s"]  # the plan up to the longest hold
assert abs(res["time_s"][-1] - end) < 1e-6 * end + 1e-9, "time_s does not end at the horizon (or endurance_s)"
assert len(res["indices"]["per_muscle"]) == len(res["muscles"])
# stimulation channels: one schedule each, at the requested rate up to the end of the plan, the
# linear map of the excitation (docs/model.md, stimulation schedules)
chans = [m for m in req.get("muscles", []) if "stimulation" in m]
assert ("stimulation" in res) == bool(chans), "a schedule without a channel, or none with one"
if chans:
    st = res["stimulation"]
    rate = req.get("output", {}).get("stimulation_rate_hz", 50)
    ns = int(res["time_s"][-1] * rate * (1 + 1e-9)) + 1
    assert st["rate_hz"] == rate and len(st["time_s"]) == ns, (rate, len(st["time_s"]), ns)
    assert [c["muscle"] for c in st["channels"]] == [m["name"] for m in chans]
    d = st["delivered"]
    assert d["passed"] == (d["max_relative_moment_error"] <= d["moment_error_threshold"]), d
    assert d["passed"], f"the schedules as delivered do not hold the load: {d['message']}"
    for c, m in zip(st["channels"], chans):
        q = m["stimulation"].get("pulse_width_us") or m["stimulation"]["current_ma"]
        assert len(c["excitation"]) == len(c["value"]) == ns
        for u, v in zip(c["excitation"], c["value"]):
            want = 0 if u <= 1e-6 else q["threshold"] + u * (q["saturation"] - q["threshold"])
            assert abs(v - want) <= 1e-9 * q["saturation"], (c["channel"], u, v, want)
print(f'  {res["solver"]["status"]}, {res["solver"]["iterations"]} iterations, '
      f'objective {res["solver"]["objective"]:.6g}, fatigue_s {res["indices"]["fatigue_s"]:.4g}, '
      f'activation_s {res["indices"]["activation_s"]:.4g}, verification passed: {res["verification"]["passed"]}')
PY
    then
        echo "FAIL $n: inconsistent result"; fail=$((fail + 1)); continue
    fi
    echo "ok   $n (${ms} ms)"
    pass=$((pass + 1))
done
for f in "$root"/api/examples/sweeps/*.json; do
    n=sweeps/$(basename "$f")
    start=$(date +%s%N)
    rm -rf "$tmp/res"
    "$myoshare" sweep "$f" --jobs 2 --results "$tmp/res" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    ms=$((($(date +%s%N) - start) / 1000000))
    if [ $rc -ne 0 ]; then
        echo "FAIL $n: exit $rc"; sed 's/^/    /' "$tmp/err" | tail -5; fail=$((fail + 1)); continue
    fi
    if ! "$py" "$root/tests/schema/validate.py" --instance "$root/api/schemas/sweep-summary.schema.json" "$tmp/out"; then
        echo "FAIL $n: the summary fails sweep-summary.schema.json"; fail=$((fail + 1)); continue
    fi
    bad=0
    for r in "$tmp"/res/*.json; do
        "$py" "$root/tests/schema/validate.py" --instance "$root/api/schemas/result.schema.json" "$r" ||
            { echo "FAIL $n: $(basename "$r") fails result.schema.json"; bad=1; }
    done
    [ $bad -eq 0 ] || { fail=$((fail + 1)); continue; }
    if ! "$py" - "$f" "$tmp/out" "$tmp/res" "$root/tests/schema" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[4])
import sweep_expand
sweep = json.load(open(sys.argv[1]))
rows = json.load(open(sys.argv[2]))["rows"]
variants = sweep_expand.variants(sweep)
assert len(rows) == len(variants), f"{len(rows)} rows for {len(variants)} variants"
for k, (row, (req, desc)) in enumerate(zip(rows, variants)):
    res = json.load(open(f"{sys.argv[3]}/{k}.json"))
    assert row["index"] == k and row["variant"] == desc, (k, row["variant"], desc)
    assert row["status"] == res["solver"]["status"] and row["iterations"] == res["solver"]["iterations"]
    assert row["indices"]["fatigue_s"] == res["indices"]["fatigue_s"], k
    assert row["indices"]["activation_s"] == res["indices"]["activation_s"], k
    assert row["endurance_s"] == res["endurance_s"] and row["passed"] == res["verification"]["passed"]
    assert row["status"] in ("optimal", "acceptable"), (k, row["status"], row["message"])
    assert row["passed"], (k, "verification failed")
    end = res["endurance_s"] if req["objective"]["kind"] == "endurance" and res["endurance_s"] else req["horizon_s"]
    assert abs(res["time_s"][-1] - end) < 1e-6 * end + 1e-9, "time_s does not end at the horizon"
    e = row["endurance_s"]
    print(f'  {k} {json.dumps(row["variant"])}: {row["status"]}, {row["iterations"]} iterations, '
          f'fatigue_s {row["indices"]["fatigue_s"]:.4g}, activation_s {row["indices"]["activation_s"]:.4g}'
          + (f', endurance_s {e:.4g}' if e is not None else ''))
PY
    then
        echo "FAIL $n: rows and results disagree"; fail=$((fail + 1)); continue
    fi
    echo "ok   $n (${ms} ms)"
    pass=$((pass + 1))
done
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
