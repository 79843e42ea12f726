#!/usr/bin/python3
"""tests/schema/sweep_expand.py — an independent Python reading of a sweep document
(api/schemas/sweep.schema.json, include/myoshare/sweep.h): its variants' requests and
descriptions in the sweep's order. The tests hold the C expansion (src/codec/sweep.c) to it.

  sweep_expand.py SWEEP OUTDIR   writes OUTDIR/<k>.json (variant k's request) and prints one
                                 line per variant: its description as JSON
"""
import copy
import itertools
import json
import sys



def tokens(pointer):
    assert pointer.startswith("/"), pointer
    return [t.replace("~1", "/").replace("~0", "~") for t in pointer[1:].split("/")]


def set_pointer(doc, pointer, value):
    cur = doc
    toks = tokens(pointer)
    for i, t in enumerate(toks):
        last = i == len(toks) - 1
        if isinstance(cur, list):
            assert t.isdigit() and (t == "0" or not t.startswith("0")) and int(t) < len(cur), pointer
            if last:
                cur[int(t)] = copy.deepcopy(value)
            else:
                cur = cur[int(t)]
        else:
            assert isinstance(cur, dict), pointer
            if last:
                cur[t] = copy.deepcopy(value)
            else:
                cur = cur.setdefault(t, {})


def variants(sweep, presets=None):
    """[(request, description)] in the sweep's order: variants outer, grid axes in document
    order, the last fastest. presets: the output of `myoshare presets`, for a preset base whose
    muscles are set."""
    entries = sweep.get("variants", [{}])
    grid = sweep.get("grid", {})
    axes = list(grid.items())
    pointers = list(grid) + [p for e in entries for p in e]
    base = sweep["base"]
    if any(p == "/muscles" or p.startswith("/muscles/") for p in pointers) and "preset" in base \
            and "muscles" not in base:
        preset = next(p for p in presets["presets"] if p["name"] == base["preset"])
        base = copy.deepcopy(base)
        del base["preset"]
        base["muscles"] = preset["muscles"]
        base["load"] = dict(preset["load"], **base.get("load", {}))
    out = []
    for entry in entries:
        for point in itertools.product(*[values for _, values in axes]):
            req = copy.deepcopy(base)
            desc = {}
            for p, v in entry.items():
                set_pointer(req, p, v)
                desc[p] = v
            for (p, _), v in zip(axes, point):
                set_pointer(req, p, v)
                desc[p] = v
            out.append((req, desc))
    return out


def main():
    sweep = json.load(open(sys.argv[1]))
    for k, (req, desc) in enumerate(variants(sweep)):
        with open(f"{sys.argv[2]}/{k}.json", "w") as f:
            json.dump(req, f)
        print(json.dumps(desc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
