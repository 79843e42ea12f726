#!/usr/bin/python3
"""Checks a CSV, OpenSim .sto or schedule export of a result against the result's JSON, value by value
(docs/api.md, "Result exports"). Used by test_cli.sh and test_service.py.

  export_check.py RESULT.json TABLE csv|sto|schedule     exit 1 with the first difference
"""
import csv
import io
import json
import sys

SERIES = ["excitation", "active", "resting", "fatigued", "activation", "force_n"]
STO_SERIES = ["excitation", "activation", "active", "resting", "fatigued"]


def parse_csv(text):
    """(header, rows of floats) of an RFC 4180 CSV text."""
    rows = list(csv.reader(io.StringIO(text, newline="")))
    assert rows, "empty CSV"
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def parse_sto(text):
    """(header fields, labels, rows of floats) of an OpenSim storage file."""
    lines = text.split("\n")
    assert lines[-1] == "", "the file does not end with a newline"
    lines = lines[:-1]
    end = lines.index("endheader")
    head = {"name": lines[0]}
    for line in lines[1:end]:
        key, _, value = line.partition("=")
        assert _ == "=", f"header line without '=': {line!r}"
        head[key] = value
    labels = lines[end + 1].split("\t")
    rows = [[float(x) for x in line.split("\t")] for line in lines[end + 2:]]
    return head, labels, rows


def check_csv(result, text):
    header, rows = parse_csv(text)
    names = [m["name"] for m in result["muscles"]]
    want = ["time_s"] + [f"{n}.{q}" for n in names for q in SERIES] + ["moment_residual_nm"]
    assert header == want, f"CSV header {header} != {want}"
    assert len(rows) == len(result["time_s"]), f"{len(rows)} rows, {len(result['time_s'])} samples"
    for j, row in enumerate(rows):
        assert len(row) == len(want), f"row {j} has {len(row)} cells"
        expect = [result["time_s"][j]]
        for m in result["muscles"]:
            expect += [m[q][j] for q in SERIES]
        expect.append(result["moment_residual_nm"][j])
        for k, (a, b) in enumerate(zip(row, expect)):
            assert a == b, f"row {j} column {want[k]}: {a!r} != JSON {b!r}"
    return len(rows)


def check_sto(result, text):
    head, labels, rows = parse_sto(text)
    names = [m["name"] for m in result["muscles"]]
    want = ["time"] + [f"{n}.{q}" for n in names for q in STO_SERIES]
    assert head.get("version") == "1", head
    assert head.get("inDegrees") == "no", head
    assert int(head["nRows"]) == len(rows) == len(result["time_s"]), (head, len(rows))
    assert int(head["nColumns"]) == len(labels) == len(want), (head, labels)
    assert labels == want, f"labels {labels} != {want}"
    for j, row in enumerate(rows):
        assert len(row) == len(want), f"row {j} has {len(row)} values"
        expect = [result["time_s"][j]]
        for m in result["muscles"]:
            expect += [m[q][j] for q in STO_SERIES]
        for k, (a, b) in enumerate(zip(row, expect)):
            assert a == b, f"row {j} column {want[k]}: {a!r} != JSON {b!r}"
    return len(rows)


def check_schedule(result, text):
    header, rows = parse_csv(text)
    st = result["stimulation"]
    want = ["time_s"] + [f"{c['channel']}." + ("pulse_width_us" if c["unit"] == "us" else
                                               "current_ma") for c in st["channels"]]
    assert header == want, f"schedule header {header} != {want}"
    assert len(rows) == len(st["time_s"]), f"{len(rows)} rows, {len(st['time_s'])} updates"
    for j, row in enumerate(rows):
        expect = [st["time_s"][j]] + [c["value"][j] for c in st["channels"]]
        assert row == expect, f"row {j}: {row} != JSON {expect}"
    return len(rows)


def main():
    result = json.load(open(sys.argv[1]))
    text = open(sys.argv[2], newline="").read()
    fmt = sys.argv[3]
    try:
        check = {"csv": check_csv, "sto": check_sto, "schedule": check_schedule}[fmt]
        n = check(result, text)
    except (AssertionError, ValueError, KeyError) as e:
        print(f"FAIL {fmt}: {e}")
        return 1
    print(f"ok {fmt}: {n} rows equal the JSON")
    return 0


if __name__ == "__main__":
    sys.exit(main())
