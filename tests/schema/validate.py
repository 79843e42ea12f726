#!/usr/bin/python3
"""tests/schema/validate.py — the api/ JSON Schemas against the examples (suite 'schema').

Usage:
  validate.py SOURCE_ROOT               the schemas are valid 2020-12 schemas, every
                                        api/examples/*.json and api/examples/cancel/*.json
                                        pass request.schema.json and every
                                        api/examples/invalid/*.json (but cases.json) fails it;
                                        every api/examples/sweeps/*.json passes
                                        sweep.schema.json and each of its variants (as
                                        tests/schema/sweep_expand.py reads it) passes
                                        request.schema.json
  validate.py --instance SCHEMA FILE    validate one JSON file (or - for stdin) against one
                                        schema (used by the shell tests)
  validate.py --defaults SOURCE_ROOT FILE [REQUEST]
                                        every "default" of request.schema.json equals the value
                                        in FILE, a canonical request printed by `myoshare
                                        validate` (so the schema documents the C defaults);
                                        members given in REQUEST are not compared

Run with Debian's /usr/bin/python3, which has python3-jsonschema. Exit 77 (skip) without it.
"""
import json
import os
import sys

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:
    print("jsonschema is not installed: skipping", file=sys.stderr)
    sys.exit(77)


def load(path):
    if path == "-":
        return json.load(sys.stdin)
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def validator(schema):
    return Draft202012Validator(schema, format_checker=Draft202012Validator.FORMAT_CHECKER)


def errors_of(schema, instance):
    return sorted(validator(schema).iter_errors(instance), key=lambda e: list(e.absolute_path))


def where(err):
    return "/" + "/".join(str(p) for p in err.absolute_path)


def check_all(root):
    failures = 0
    schemas = {}
    sdir = os.path.join(root, "api", "schemas")
    for name in ("request", "result", "problem", "service", "sweep", "sweep-summary"):
        path = os.path.join(sdir, name + ".schema.json")
        schema = load(path)
        if schema.get("$schema") != "https://json-schema.org/draft/2020-12/schema":
            print(f"FAIL {path}: $schema is not 2020-12")
            failures += 1
        try:
            Draft202012Validator.check_schema(schema)
        except jsonschema.exceptions.SchemaError as e:
            print(f"FAIL {path}: not a valid schema: {e.message}")
            failures += 1
        schemas[name] = schema

    edir = os.path.join(root, "api", "examples")
    # api/examples/*.json, and the ones too long to solve in the suite (api/examples/cancel/)
    examples = sorted(f for f in os.listdir(edir) if f.endswith(".json"))
    examples += sorted("cancel/" + f for f in os.listdir(os.path.join(edir, "cancel"))
                       if f.endswith(".json"))
    if not examples:
        print("FAIL no examples")
        failures += 1
    for f in examples:
        errs = errors_of(schemas["request"], load(os.path.join(edir, f)))
        for e in errs:
            print(f"FAIL examples/{f}: {where(e)}: {e.message}")
        failures += len(errs) > 0
        if not errs:
            print(f"ok   examples/{f}")

    # sweeps: the document, then every variant's request (api/examples/sweeps/)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import sweep_expand
    sdir_ex = os.path.join(edir, "sweeps")
    sweeps = sorted(f for f in os.listdir(sdir_ex) if f.endswith(".json"))
    if not sweeps:
        print("FAIL no sweep examples")
        failures += 1
    for f in sweeps:
        doc = load(os.path.join(sdir_ex, f))
        errs = errors_of(schemas["sweep"], doc)
        for e in errs:
            print(f"FAIL examples/sweeps/{f}: {where(e)}: {e.message}")
        failures += len(errs) > 0
        if errs:
            continue
        bad = 0
        expanded = sweep_expand.variants(doc)
        for k, (req, _) in enumerate(expanded):
            for e in errors_of(schemas["request"], req):
                print(f"FAIL examples/sweeps/{f}: variant {k}: {where(e)}: {e.message}")
                bad += 1
        failures += bad > 0
        if not bad:
            print(f"ok   examples/sweeps/{f} ({len(expanded)} variants)")

    idir = os.path.join(edir, "invalid")
    cases = load(os.path.join(idir, "cases.json"))
    invalid = sorted(f for f in os.listdir(idir) if f.endswith(".json") and f != "cases.json")
    for f in invalid:
        if f not in cases:
            print(f"FAIL invalid/{f}: no entry in invalid/cases.json")
            failures += 1
            continue
        errs = errors_of(schemas["request"], load(os.path.join(idir, f)))
        if not errs:
            print(f"FAIL invalid/{f}: passes the schema (expected {cases[f]['pointer']} to fail)")
            failures += 1
        else:
            print(f"ok   invalid/{f} fails: {where(errs[0])}: {errs[0].message[:80]}")
    for f in cases:
        if f not in invalid:
            print(f"FAIL invalid/cases.json lists {f}, which does not exist")
            failures += 1
    print(f"{failures} failure(s)")
    return 1 if failures else 0


def check_instance(schema_path, path):
    errs = errors_of(load(schema_path), load(path))
    for e in errs[:20]:
        print(f"{where(e)}: {e.message[:200]}", file=sys.stderr)
    return 1 if errs else 0


def defaults_in(schema, node, path, out):
    """Collects (path in the request, default) for every property with a default."""
    if isinstance(node, dict):
        if "$ref" in node:
            ref = node["$ref"].split("/")[-1]
            defaults_in(schema, schema["$defs"][ref], path, out)
        for key, sub in node.get("properties", {}).items():
            if "default" in sub:
                out.append((path + [key], sub["default"]))
            sub_path = path + [key]
            if sub.get("type") == "array" and "items" in sub:
                defaults_in(schema, sub["items"], sub_path + [0], out)
            else:
                defaults_in(schema, sub, sub_path, out)


def lookup(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def check_defaults(root, canonical_path, request_path=None):
    schema = load(os.path.join(root, "api", "schemas", "request.schema.json"))
    canonical = load(canonical_path)
    given = load(request_path) if request_path else {}
    found = []
    defaults_in(schema, schema, [], found)
    failures = 0
    for path, default in found:
        try:
            lookup(given, path)
            continue  # set by the request, not a default
        except (KeyError, IndexError, TypeError):
            pass
        try:
            node = lookup(canonical, path)
        except (KeyError, IndexError):
            continue  # fields only present with another method or kind
        if node != default:
            print(f"FAIL /{'/'.join(map(str, path))}: schema default {default!r}, C default {node!r}")
            failures += 1
    print(f"{len(found)} defaults checked, {failures} failure(s)")
    return 1 if failures else 0


def main(argv):
    if len(argv) == 2:
        return check_all(argv[1])
    if len(argv) == 4 and argv[1] == "--instance":
        return check_instance(argv[2], argv[3])
    if len(argv) in (4, 5) and argv[1] == "--defaults":
        return check_defaults(*argv[2:])
    print(__doc__, file=sys.stderr)
    return 99


if __name__ == "__main__":
    sys.exit(main(sys.argv))
