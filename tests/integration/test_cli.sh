#!/bin/bash
# tests/integration/test_cli.sh — the myoshare CLI: validate every example and every invalid
# example, presets, usage and exit codes, the exports (solve --format csv|sto and export, on
# one small solve of a tenth of a second), parsed and compared with the JSON, and a small sweep
# checked against solving each of its variants alone (suite 'integration').
#
# usage: test_cli.sh MYOSHARE SOURCE_ROOT
set -u
myoshare=$1
root=$2
py=/usr/bin/python3
validate_py=$root/tests/schema/validate.py
have_schema=0
if [ -x "$py" ] && "$py" -c 'import jsonschema' 2>/dev/null; then have_schema=1; fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }

# run NAME EXPECTED_RC CMD... : stdout in $tmp/out, stderr in $tmp/err
run() {
    local name=$1 want=$2
    shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"
    local rc=$?
    if [ "$rc" -ne "$want" ]; then
        bad "$name: exit $rc, expected $want"
        sed 's/^/    stderr: /' "$tmp/err" | head -5
        return 1
    fi
    ok
    return 0
}

# Valid examples: exit 0, canonical request on stdout, one line, and it validates again
# (and against the schema).
for f in "$root"/api/examples/*.json; do
    n=$(basename "$f")
    run "validate $n" 0 "$myoshare" validate "$f" || continue
    [ "$(wc -l <"$tmp/out")" -eq 1 ] && ok || bad "validate $n: output is not one line"
    cp "$tmp/out" "$tmp/canon.json"
    run "validate canonical $n" 0 "$myoshare" validate "$tmp/canon.json" &&
        { cmp -s "$tmp/out" "$tmp/canon.json" && ok || bad "validate $n: canonical form is not a fixed point"; }
    run "validate $n from stdin" 0 "$myoshare" validate - <"$f"
    if [ $have_schema -eq 1 ]; then
        "$py" "$validate_py" --instance "$root/api/schemas/request.schema.json" "$tmp/canon.json" &&
            ok || bad "canonical $n fails request.schema.json"
    fi
done

# The defaults the schema documents are the defaults the C code fills in.
if [ $have_schema -eq 1 ]; then
    for extra in '' ',"discretization":{"method":"fourier"}' ',"initial_state":{"kind":"rest"}'; do
        echo "{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":20$extra}" >"$tmp/min.json"
        run "validate minimal$extra" 0 "$myoshare" validate "$tmp/min.json" || continue
        "$py" "$validate_py" --defaults "$root" "$tmp/out" "$tmp/min.json" >"$tmp/defaults" &&
            ok || { bad "schema defaults differ from the C defaults ($extra)"; cat "$tmp/defaults"; }
    done
fi

# Invalid examples: exit 2, a problem document on stderr naming the expected pointer.
cases=$root/api/examples/invalid/cases.json
for f in "$root"/api/examples/invalid/*.json; do
    n=$(basename "$f")
    [ "$n" = cases.json ] && continue
    pointer=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]]["pointer"])' "$cases" "$n" 2>/dev/null) ||
        { bad "$n has no entry in cases.json"; continue; }
    run "validate invalid/$n" 2 "$myoshare" validate "$f" || continue
    [ -s "$tmp/out" ] && bad "invalid/$n: something on stdout"
    grep -qF "\"pointer\":\"$pointer\"" "$tmp/err" && ok ||
        { bad "invalid/$n: pointer $pointer not in the problem document"; sed 's/^/    /' "$tmp/err"; }
    grep -qF '"status":422' "$tmp/err" && ok || bad "invalid/$n: status is not 422"
    if [ $have_schema -eq 1 ]; then
        "$py" "$validate_py" --instance "$root/api/schemas/problem.schema.json" "$tmp/err" &&
            ok || bad "invalid/$n: the problem document fails problem.schema.json"
    fi
    # solve refuses it the same way
    run "solve invalid/$n" 2 "$myoshare" solve "$f" &&
        { grep -qF "\"pointer\":\"$pointer\"" "$tmp/err" && ok || bad "solve invalid/$n: pointer $pointer missing"; }
done

# Rules the schema cannot say, with their pointers: a given initial state whose fractions do
# not sum to 1, or that lists fewer values than muscles.
given='{"preset":"elbow-flexors","objective":{"kind":"fatigue"},"horizon_s":5,"initial_state":{"kind":"given",'
for c in '"Ma":[0.3,0.3,0.3],"Mr":[0.6,0.7,0.6],"Mf":[0.1,0,0.2]}}|/initial_state/Mr/2' \
         '"Ma":[0.3,0.3],"Mr":[0.7,0.7],"Mf":[0,0]}}|/initial_state/Ma'; do
    echo "$given${c%|*}" >"$tmp/given.json"
    run "validate given ${c#*|}" 2 "$myoshare" validate "$tmp/given.json" &&
        { grep -qF "\"pointer\":\"${c#*|}\"" "$tmp/err" && grep -qF '"status":422' "$tmp/err" && ok ||
            { bad "given: pointer ${c#*|} not in the problem document"; sed 's/^/    /' "$tmp/err"; }; }
done

# Moment arms as polynomials in the elbow angle, rules the schema cannot say: the arm at the
# request's angle must be > 0 (here 0.05 - 1e-3 * 60 < 0), and the angle inside the fit's range.
arm='{"muscles":[{"name":"A","f0max_n":900,"moment_arm_m":{"coefficients_m":[0.05,-1e-3],"angle_unit":"deg"'
for c in '}}],"load":{"weight_n":20,"com_distance_m":0.279,"elbow_angle_deg":60},"objective":{"kind":"activation"},"horizon_s":5}|/muscles/0/moment_arm_m' \
         ',"range":[10,40]}}],"load":{"weight_n":20,"com_distance_m":0.279,"elbow_angle_deg":45},"objective":{"kind":"activation"},"horizon_s":5}|/load/elbow_angle_deg'; do
    echo "$arm${c%|*}" >"$tmp/arm.json"
    run "validate arm ${c#*|}" 2 "$myoshare" validate "$tmp/arm.json" &&
        { grep -qF "\"pointer\":\"${c#*|}\"" "$tmp/err" && grep -qF '"status":422' "$tmp/err" && ok ||
            { bad "arm: pointer ${c#*|} not in the problem document"; sed 's/^/    /' "$tmp/err"; }; }
done

# Task profiles, rules the schema cannot say: longer than the configured limit of the horizon
# (3600 s), not covering the horizon without repeat, too many load steps for the grid, a ramp
# longer than the first phase.
prof='{"preset":"elbow-flexors","objective":{"kind":"fatigue"},'
for c in '"load":{"profile":{"phases":[{"duration_s":3000,"fraction":1},{"duration_s":3000,"fraction":0}]}},"horizon_s":30}|/load/profile/phases' \
         '"load":{"profile":{"phases":[{"duration_s":5,"fraction":1},{"duration_s":5,"fraction":0}]}},"horizon_s":30}|/load/profile/phases' \
         '"load":{"profile":{"phases":[{"duration_s":0.05,"fraction":1},{"duration_s":0.05,"weight_n":0}],"repeat":true}},"horizon_s":30}|/discretization/intervals' \
         '"load":{"profile":{"phases":[{"duration_s":5,"fraction":1},{"duration_s":5,"fraction":0}],"repeat":true}},"horizon_s":30,"initial_state":{"kind":"rest","ramp_s":6}}|/initial_state/ramp_s'; do
    echo "$prof${c%|*}" >"$tmp/profile.json"
    run "validate profile ${c#*|}" 2 "$myoshare" validate "$tmp/profile.json" &&
        { grep -qF "\"pointer\":\"${c#*|}\"" "$tmp/err" && grep -qF '"status":422' "$tmp/err" && ok ||
            { bad "profile: pointer ${c#*|} not in the problem document"; sed 's/^/    /' "$tmp/err"; }; }
done

# Stimulation channels: the rules the schema cannot say (saturation above threshold, one channel
# per muscle, the output cap counting the updates), with their pointers.
stim='{"muscles":[{"name":"BIC","f0max_n":849.29,"moment_arm_m":0.0483,"stimulation":{"channel":1,"frequency_hz":30,'
for c in '"pulse_width_us":{"threshold":300,"saturation":200}}}],"horizon_s":5|/muscles/0/stimulation/pulse_width_us/saturation' \
         '"current_ma":{"threshold":20,"saturation":20}}}],"horizon_s":5|/muscles/0/stimulation/current_ma/saturation' \
         '"current_ma":{"threshold":2,"saturation":20}}},{"name":"BRA","f0max_n":583.76,"moment_arm_m":0.0303,"stimulation":{"channel":1,"frequency_hz":30,"current_ma":{"threshold":2,"saturation":20}}}],"horizon_s":5|/muscles/1/stimulation/channel' \
         '"current_ma":{"threshold":2,"saturation":20}}}],"horizon_s":3600,"output":{"stimulation_rate_hz":1000}|/output/stimulation_rate_hz'; do
    echo "$stim${c%|*},\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":\"fatigue\"}}" >"$tmp/stim.json"
    run "validate stimulation ${c#*|}" 2 "$myoshare" validate "$tmp/stim.json" &&
        { grep -qF "\"pointer\":\"${c#*|}\"" "$tmp/err" && grep -qF '"status":422' "$tmp/err" && ok ||
            { bad "stimulation: pointer ${c#*|} not in the problem document"; sed 's/^/    /' "$tmp/err"; }; }
done

# Exports: one small solve with stimulation channels; CSV, .sto and the schedule CSV parsed and
# compared value by value with the JSON; `export` of the JSON gives the same bytes as `solve --format`; the
# schedule is the linear map of the excitation (docs/model.md, stimulation schedules).
"$py" - "$root/api/examples/fes-schedule.json" "$tmp/small.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
r["horizon_s"] = 2
r["discretization"]["intervals"] = 20
json.dump(r, open(sys.argv[2], "w"))
PY
check_py=$root/tests/integration/export_check.py
if run "solve --format json" 0 "$myoshare" solve "$tmp/small.json" --format json; then
    cp "$tmp/out" "$tmp/small.result.json"
    [ "$(wc -l <"$tmp/out")" -eq 1 ] && ok || bad "solve --format json: not one line"
    if [ $have_schema -eq 1 ]; then
        "$py" "$validate_py" --instance "$root/api/schemas/result.schema.json" "$tmp/out" &&
            ok || bad "the result with schedules fails result.schema.json"
    fi
    "$py" - "$tmp/small.json" "$tmp/small.result.json" <<'PY' && ok || bad "the schedule is not the linear map of the excitation"
import json, sys
req, res = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
st = res["stimulation"]
rate = req["output"]["stimulation_rate_hz"]
n = int(2 * rate + 1e-9) + 1
assert st["rate_hz"] == rate and len(st["time_s"]) == n, (st["rate_hz"], len(st["time_s"]))
assert all(abs(t - j / rate) < 1e-12 for j, t in enumerate(st["time_s"]))
assert [c["muscle"] for c in st["channels"]] == [m["name"] for m in req["muscles"]]
for c, m in zip(st["channels"], req["muscles"]):
    s = m["stimulation"]
    q = "pulse_width_us" if "pulse_width_us" in s else "current_ma"
    assert c["channel"] == s["channel"] and c["frequency_hz"] == s["frequency_hz"]
    assert c["quantity"] == q.split("_")[0] + ("_width" if q == "pulse_width_us" else "")
    assert c["unit"] == ("us" if q == "pulse_width_us" else "mA")
    lo, hi = s[q]["threshold"], s[q]["saturation"]
    assert len(c["excitation"]) == len(c["value"]) == n
    for u, v in zip(c["excitation"], c["value"]):
        want = 0.0 if u <= 1e-6 else lo + u * (hi - lo)
        assert abs(v - want) <= 1e-9 * max(1.0, hi), (u, v, want)
PY
    for fmt in csv sto schedule; do
        run "solve --format $fmt" 0 "$myoshare" solve "$tmp/small.json" --format $fmt || continue
        cp "$tmp/out" "$tmp/small.$fmt"
        "$py" "$check_py" "$tmp/small.result.json" "$tmp/small.$fmt" $fmt >"$tmp/check" &&
            ok || { bad "solve --format $fmt differs from the JSON"; cat "$tmp/check"; }
        run "export --format $fmt" 0 "$myoshare" export "$tmp/small.result.json" --format $fmt &&
            { cmp -s "$tmp/out" "$tmp/small.$fmt" && ok || bad "export --format $fmt differs from solve --format $fmt"; }
        run "export --format $fmt from stdin" 0 "$myoshare" export - --format $fmt <"$tmp/small.result.json"
    done
fi
echo '{"time_s":[0,1],"muscles":[]}' >"$tmp/notresult.json"
run "export of a non-result" 2 "$myoshare" export "$tmp/notresult.json" --format csv &&
    { grep -qF '"pointer":"/moment_residual_nm"' "$tmp/err" && ok || bad "export of a non-result: no pointer"; }

# Malformed JSON: 400 with a byte offset; a missing file: exit 1.
printf '{"preset": "elbow-flexors",' >"$tmp/trunc.json"
run "validate truncated" 2 "$myoshare" validate "$tmp/trunc.json" &&
    { grep -qF '"status":400' "$tmp/err" && grep -qF 'byte offset' "$tmp/err" && ok || bad "truncated: not a 400 with an offset"; }
run "solve truncated" 2 "$myoshare" solve "$tmp/trunc.json"
printf '' >"$tmp/empty.json"
run "validate empty" 2 "$myoshare" validate "$tmp/empty.json"
run "solve bad stdin" 2 "$myoshare" solve - < <(printf '[1,2')
run "validate missing file" 1 "$myoshare" validate "$tmp/does-not-exist.json"
run "solve missing file" 1 "$myoshare" solve "$tmp/does-not-exist.json"
run "validate a directory" 1 "$myoshare" validate "$tmp"

# The size cap: 64 MiB + 1 byte is refused with a clear error, without solving.
head -c $((64 * 1024 * 1024 + 1)) /dev/zero | tr '\0' ' ' >"$tmp/huge.json"
run "validate 64 MiB + 1" 2 "$myoshare" validate "$tmp/huge.json" &&
    { grep -qF '"status":413' "$tmp/err" && grep -qF '64 MiB' "$tmp/err" && ok || bad "huge: no 413 document"; }
rm -f "$tmp/huge.json"

# presets
run "presets" 0 "$myoshare" presets &&
    { "$py" -c 'import json,sys; d=json.load(open(sys.argv[1])); p=[x for x in d["presets"] if x["name"]=="elbow-flexors"][0]; assert len(p["muscles"])==3' "$tmp/out" &&
        ok || bad "presets output is not JSON with elbow-flexors"; }

# help, version, usage errors
run "--help" 0 "$myoshare" --help && { grep -q 'usage: myoshare' "$tmp/out" && ok || bad "--help prints no usage"; }
run "-h" 0 "$myoshare" -h
run "solve --help" 0 "$myoshare" solve --help && { grep -q 'usage: myoshare solve' "$tmp/out" && ok || bad "solve --help"; }
run "validate -h" 0 "$myoshare" validate -h
run "presets --help" 0 "$myoshare" presets --help
run "--version" 0 "$myoshare" --version && { grep -q '^myoshare [0-9]' "$tmp/out" && ok || bad "--version"; }
# what --help says of exit 2 for a usage error: what is wrong, then the usage, on stderr, and
# nothing on stdout
usage_error() { # NAME ARGS...
    local name=$1
    shift
    run "$name" 2 "$myoshare" "$@" || return
    [ ! -s "$tmp/out" ] && head -1 "$tmp/err" | grep -q '^myoshare: ' && grep -q '^usage: myoshare' "$tmp/err" &&
        ok || { bad "$name: not 'myoshare: WHAT' and the usage on stderr, nothing on stdout"; sed 's/^/    /' "$tmp/err" | head -3; }
}

"$myoshare" --help | tr -s ' \n' ' ' | grep -qF 'or a usage error (what is wrong, then the usage, on stderr; nothing on stdout)' &&
    ok || bad "--help no longer says what a usage error does"
usage_error "no arguments"
usage_error "unknown command" frobnicate
usage_error "unknown option" --frobnicate
usage_error "solve unknown option" solve --fast "$root/api/examples/paper-activation.json"
usage_error "solve no file" solve
usage_error "solve two files" solve a.json b.json
usage_error "validate no file" validate
usage_error "presets extra argument" presets extra
usage_error "solve unknown format" solve "$root/api/examples/paper-activation.json" --format xml
usage_error "solve --format without a value" solve "$root/api/examples/paper-activation.json" --format
usage_error "export without --format" export "$root/api/examples/paper-activation.json"
usage_error "export --format json" export - --format json
usage_error "export no file" export --format csv
run "solve --format schedule without a channel" 2 "$myoshare" solve "$root/api/examples/paper-activation.json" --format schedule &&
    { [ ! -s "$tmp/out" ] && grep -qF '"pointer":"/muscles"' "$tmp/err" && ok || bad "schedule without a channel: no problem document"; }

# ---- sweep (issue #19): a small sweep with 2 workers; every row equals solving its variant
# alone; CSV read back; a bad variant, a bad pointer and the limit refused with their pointers
# and nothing solved; a worker killed mid-solve gives an error row; SIGINT cancels.
if [ $have_schema -eq 1 ]; then
    cat >"$tmp/sweep.json" <<'EOF'
{"base": {"preset": "elbow-flexors", "objective": {"kind": "activation"}, "horizon_s": 4,
          "discretization": {"intervals": 50}},
 "variants": [{"/objective/kind": "activation"}, {"/objective/kind": "fatigue"}],
 "grid": {"/load/weight_n": [80, 118.78]}}
EOF
    mkdir -p "$tmp/alone"
    "$py" "$root/tests/schema/sweep_expand.py" "$tmp/sweep.json" "$tmp/alone" >"$tmp/alone/variants" ||
        bad "sweep_expand.py failed"
    for k in 0 1 2 3; do
        "$myoshare" solve "$tmp/alone/$k.json" >"$tmp/alone/$k.result" 2>"$tmp/err" ||
            { bad "solve variant $k alone"; cat "$tmp/err"; }
    done
    run "sweep --jobs 2" 0 "$myoshare" sweep "$tmp/sweep.json" --jobs 2 --results "$tmp/res" && {
        [ "$(wc -l <"$tmp/out")" -eq 1 ] && ok || bad "sweep: the summary is not one line"
        cp "$tmp/out" "$tmp/summary.json"
        "$py" "$validate_py" --instance "$root/api/schemas/sweep-summary.schema.json" "$tmp/summary.json" &&
            ok || bad "sweep: the summary fails sweep-summary.schema.json"
        for k in 0 1 2 3; do
            "$py" "$validate_py" --instance "$root/api/schemas/result.schema.json" "$tmp/res/$k.json" &&
                ok || bad "sweep: results/$k.json fails result.schema.json"
        done
        # each row and each result file against the variant solved alone by `myoshare solve`
        # (bit for bit: the same calls in a fresh process), in the order of the Python reading
        "$py" - "$tmp/summary.json" "$tmp/alone" "$tmp/res" <<'PY' && ok || bad "sweep: rows differ from solving each variant alone"
import json, sys
summary = json.load(open(sys.argv[1]))
descs = [json.loads(x) for x in open(sys.argv[2] + "/variants")]
assert summary["variants"] == 4 and len(summary["rows"]) == 4, summary["variants"]
for k, row in enumerate(summary["rows"]):
    alone = json.load(open(f"{sys.argv[2]}/{k}.result"))
    full = json.load(open(f"{sys.argv[3]}/{k}.json"))
    assert row["index"] == k and row["variant"] == descs[k], (k, row["variant"], descs[k])
    want = {"status": alone["solver"]["status"], "message": alone["solver"]["message"],
            "iterations": alone["solver"]["iterations"],
            "indices": {x: alone["indices"][x] for x in ("exponent", "fatigue_s", "activation_s")},
            "objective_value": alone["solver"]["objective"],
            "endurance_s": alone["endurance_s"], "static_endurance_s": alone["static_endurance_s"],
            "max_moment_residual_nm": alone["verification"]["max_moment_residual_nm"],
            "max_relative_moment_error": alone["verification"]["max_relative_moment_error"],
            "passed": alone["verification"]["passed"]}
    for key, v in want.items():
        assert row[key] == v, (k, key, row[key], v)
    assert row["wall_time_s"] == full["solver"]["wall_time_s"], k
    for r in (alone, full):  # timings aside, the full result is the one solved alone
        for t in ("wall_time_s", "eval_time_s"):
            del r["solver"][t]
    assert full == alone, f"results/{k}.json differs from solving variant {k} alone"
    assert row["status"] == "optimal" and row["passed"], row
kinds = [r["variant"]["/objective/kind"] for r in summary["rows"]]
assert kinds == ["activation", "activation", "fatigue", "fatigue"], kinds
# the directions of Table 2 at both weights: less fatigue, more activation
for w in (0, 1):
    a, f = summary["rows"][w]["indices"], summary["rows"][2 + w]["indices"]
    assert f["fatigue_s"] < a["fatigue_s"] and f["activation_s"] > a["activation_s"], (a, f)
PY
    }
    # CSV: a header with units, one line per row, the same values
    run "sweep --format csv" 0 "$myoshare" sweep "$tmp/sweep.json" --jobs 2 --format csv &&
        "$py" - "$tmp/out" "$tmp/summary.json" <<'PY' && ok || bad "sweep: the CSV differs from the JSON summary"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1], newline="")))
summary = json.load(open(sys.argv[2]))["rows"]
head = open(sys.argv[1]).readline().strip().split(",")
assert head[:3] == ["index", "/objective/kind", "/load/weight_n"], head
assert "fatigue_s [s]" in head and "max_moment_residual_nm [N m]" in head, head
assert len(rows) == len(summary) == 4
for r, s in zip(rows, summary):
    assert int(r["index"]) == s["index"] and r["status"] == s["status"]
    assert r["/objective/kind"] == s["variant"]["/objective/kind"]
    assert float(r["/load/weight_n"]) == s["variant"]["/load/weight_n"]
    assert float(r["fatigue_s [s]"]) == s["indices"]["fatigue_s"]
    assert float(r["activation_s [s]"]) == s["indices"]["activation_s"]
    assert float(r["objective_value"]) == s["objective_value"]
    assert r["endurance_s [s]"] == "" and s["endurance_s"] is None
    assert float(r["max_moment_residual_nm [N m]"]) == s["max_moment_residual_nm"]
    assert r["passed"] == "true" and r["message"] == s["message"]
PY
    # the same sweep from stdin, one worker: the same rows but the wall times; --progress
    # prints each row on stderr as it finishes (one worker: in order)
    run "sweep - --jobs 1 --progress" 0 "$myoshare" sweep - --jobs 1 --progress <"$tmp/sweep.json" &&
        "$py" -c '
import json, sys
a, b = (json.load(open(f))["rows"] for f in sys.argv[1:3])
p = [json.loads(x) for x in open(sys.argv[3]) if x.strip()]
assert p == a, "the progress lines are not the rows"
for r in a + b:
    del r["wall_time_s"]
assert a == b' "$tmp/out" "$tmp/summary.json" "$tmp/err" && ok || bad "sweep --jobs 1 differs from --jobs 2"

    # --warm-start (docs/performance.md, "Sweeps"): the weight 118.78 starts from 80's plan,
    # for fatigue only; activation and every first value of a chain are their cold rows, bit
    # for bit; the warm row is optimal and verified (its digits are another local optimum's)
    run "sweep --warm-start" 0 "$myoshare" sweep "$tmp/sweep.json" --jobs 1 --warm-start &&
        "$py" -c '
import json, sys
w, c = (json.load(open(f))["rows"] for f in sys.argv[1:3])
assert len(w) == 4
for r in w + c:
    del r["wall_time_s"]
assert w[:3] == c[:3], "a row that is not warm-started differs from the cold one"
assert w[3]["variant"] == c[3]["variant"] and w[3]["status"] == "optimal" and w[3]["passed"], w[3]
assert abs(w[3]["objective_value"] - c[3]["objective_value"]) <= 0.03 * c[3]["objective_value"]
' "$tmp/out" "$tmp/summary.json" && ok || bad "sweep --warm-start"

    # a bad variant: nothing solved, the pointer of the variant's value and the field's own
    sweep_bad() { # NAME EXPECTED_RC POINTER MESSAGE_PART DOC [OPTIONS]
        local name=$1 rc=$2 pointer=$3 part=$4 doc=$5
        shift 5
        printf '%s' "$doc" >"$tmp/bad.json"
        rm -rf "$tmp/badres"
        run "sweep $name" "$rc" "$myoshare" sweep "$tmp/bad.json" --results "$tmp/badres" "$@" || return
        [ ! -s "$tmp/out" ] && [ ! -e "$tmp/badres" ] && ok || bad "sweep $name: something ran or was printed"
        grep -qF "\"pointer\":\"$pointer\"" "$tmp/err" && grep -qF "$part" "$tmp/err" && ok ||
            { bad "sweep $name: pointer $pointer ($part) not in the problem document"; sed 's/^/    /' "$tmp/err"; }
        "$py" "$validate_py" --instance "$root/api/schemas/problem.schema.json" "$tmp/err" &&
            ok || bad "sweep $name: the problem document fails problem.schema.json"
    }
    base='"base":{"preset":"elbow-flexors","objective":{"kind":"activation"},"horizon_s":4,"discretization":{"intervals":50}}'
    sweep_bad "negative weight in variant 2" 2 '/variants/2/~1load~1weight_n' 'variant 2: /load/weight_n: ' \
        "{$base,\"variants\":[{},{\"/load/weight_n\":50},{\"/load/weight_n\":-5}]}"
    sweep_bad "bad grid value" 2 '/grid/~1horizon_s/1' '"status":422' \
        "{$base,\"grid\":{\"/horizon_s\":[3,\"long\"]}}"
    sweep_bad "bad pointer" 2 '/grid/~1muscles~17~1f0max_n' 'array of 3 elements' \
        "{$base,\"grid\":{\"/muscles/7/f0max_n\":[100]}}"
    sweep_bad "over the limit" 2 '/grid' '"type":"urn:myoshare:problem:limit"' \
        "{$base,\"grid\":{\"/horizon_s\":[1,2,3,4]}}" --max-variants 3
    sweep_bad "not JSON" 2 '' '"status":400' "{$base,\"grid\":{\"/horizon_s\":[01]}}"

    # a worker killed mid-solve: its row says so, the other variant is solved
    cat >"$tmp/slow.json" <<'EOF'
{"base": {"preset": "elbow-flexors", "objective": {"kind": "fatigue"}, "horizon_s": 10,
          "discretization": {"intervals": 3000}},
 "variants": [{}, {"/objective/kind": "activation", "/discretization/intervals": 50}]}
EOF
    "$myoshare" sweep "$tmp/slow.json" --jobs 1 >"$tmp/out" 2>"$tmp/err" &
    sp=$!
    child=""
    for _ in $(seq 1 400); do
        child=$(pgrep -P "$sp" | head -1)
        [ -n "$child" ] && break
        sleep 0.05
    done
    [ -n "$child" ] && kill -KILL "$child"
    wait "$sp"
    rc=$?
    [ "$rc" -eq 0 ] && "$py" -c '
import json, sys
rows = json.load(open(sys.argv[1]))["rows"]
assert rows[0]["status"] == "error" and "signal 9" in rows[0]["message"], rows[0]
assert rows[0]["indices"] is None and rows[0]["passed"] is None
assert rows[1]["status"] == "optimal", rows[1]' "$tmp/out" && ok ||
        { bad "sweep: a killed worker does not give an error row (exit $rc)"; head -c 600 "$tmp/out"; cat "$tmp/err"; }
    # SIGINT: the running variant is cancelled, the rest never starts, the summary is printed
    "$myoshare" sweep "$tmp/slow.json" --jobs 1 >"$tmp/out" 2>"$tmp/err" &
    sp=$!
    child=""
    for _ in $(seq 1 400); do
        child=$(pgrep -P "$sp" | head -1)
        [ -n "$child" ] && break
        sleep 0.05
    done
    sleep 0.5
    kill -INT "$sp"
    wait "$sp"
    rc=$?
    [ "$rc" -eq 0 ] && "$py" -c '
import json, sys
rows = json.load(open(sys.argv[1]))["rows"]
assert [r["status"] for r in rows] == ["cancelled", "cancelled"], [r["status"] for r in rows]
assert rows[1]["message"] == "not started: interrupted"' "$tmp/out" && ok ||
        { bad "sweep: SIGINT does not cancel (exit $rc)"; head -c 600 "$tmp/out"; cat "$tmp/err"; }
fi
run "sweep --help" 0 "$myoshare" sweep --help && { grep -q 'usage: myoshare sweep' "$tmp/out" && ok || bad "sweep --help"; }
"$myoshare" --help | grep -q '^  sweep FILE' && ok || bad "--help does not list sweep"
usage_error "sweep no file" sweep
usage_error "sweep --jobs 0" sweep x.json --jobs 0
usage_error "sweep --jobs x" sweep x.json --jobs x
usage_error "sweep --format xml" sweep x.json --format xml
usage_error "sweep --max-variants 1001" sweep x.json --max-variants 1001
usage_error "sweep unknown option" sweep x.json --fast
run "sweep missing file" 1 "$myoshare" sweep "$tmp/does-not-exist.json"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
