#!/usr/bin/python3
"""tests/layers/check_layers.py — holds src/ to the layers of tests/layers/layers.txt.

Reads every #include of src/ and include/ and fails (exit 1, one line per problem) when
  - a file includes a header of a folder above its own, or of a folder its own does not use;
  - a file includes the headers of an external library (Ipopt, cJSON, SQLite, ...) that its
    folder does not use, or a public header (include/) includes an internal or external one;
  - a quoted include names no file of src/ or include/;
  - files include each other in a circle (any length);
  - a folder of src/ is missing from layers.txt, or listed there without existing;
  - a folder's meson.build does not give its library exactly the dependencies layers.txt
    lists (FOLDER_deps), or a target of src/ is compiled with another list, or a .c file of
    the folder is not named in its meson.build.
Quoted includes are resolved as the compiler does with `include_directories('include',
'src')`: the including file's folder first, then include/, then src/.

Usage: check_layers.py SOURCE_ROOT   (suite schema; exit 0 when the tree keeps its layers)
"""
import os
import re
import sys

INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)


def parse_layers(path, problems):
    """The externs {name: [header patterns]} and the layers [(folder, [uses])], bottom first."""
    externs, layers = {}, []
    for no, raw in enumerate(open(path, encoding="utf-8"), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        head, sep, rest = line.partition(":")
        if not sep:
            problems.append("%s:%d: not `FOLDER: USES...`: %s" % (path, no, raw.strip()))
            continue
        words = head.split()
        if len(words) == 2 and words[0] == "extern":
            externs[words[1]] = rest.split()
            continue
        if len(words) != 1:
            problems.append("%s:%d: not `FOLDER: USES...`: %s" % (path, no, raw.strip()))
            continue
        folder, uses = words[0], rest.split()
        below = {f for f, _ in layers}
        for use in uses:
            if use not in externs and use not in below:
                problems.append("%s:%d: %s uses %s, which is neither a folder listed above it nor"
                                " an extern" % (path, no, folder, use))
        layers.append((folder, uses))
    return externs, layers


def extern_of(header, externs):
    for name, patterns in externs.items():
        for p in patterns:
            if header == p or (p.endswith("/") and header.startswith(p)):
                return name
    return None


def source_files(root, top):
    out = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
        dirnames.sort()
        for f in sorted(filenames):
            if f.endswith((".c", ".h")):
                out.append(os.path.relpath(os.path.join(dirpath, f), root))
    return out


def resolve(root, rel, name, quoted):
    """The file (relative to root) that #include name in rel means, or None."""
    dirs = ([os.path.dirname(rel)] if quoted else []) + ["include", "src"]
    for d in dirs:
        cand = os.path.normpath(os.path.join(d, name))
        if os.path.isfile(os.path.join(root, cand)):
            return cand
    return None


def folder_of(rel):
    """The folder of src/ a file belongs to ('' for the public API in include/)."""
    parts = rel.split(os.sep)
    return parts[1] if parts[0] == "src" and len(parts) > 2 else ("" if parts[0] == "include"
                                                                  else None)


def find_cycles(graph):
    """Every elementary circle found by a depth-first search, as a list of files (a -> b -> a)."""
    cycles, state, stack = [], {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return cycles


def dep_lists(text):
    """{name: [items]} of every `NAME_deps = [ ... ]` in a meson.build."""
    out = {}
    for m in re.finditer(r"^(\w+)_deps\s*=\s*\[([^\]]*)\]", text, re.M):
        out[m.group(1)] = re.findall(r"\w+", m.group(2))
    return out


def target_calls(text):
    """(kind, argument text) of every static_library(...) and executable(...) call."""
    out = []
    for m in re.finditer(r"\b(static_library|executable)\s*\(", text):
        depth, i = 1, m.end()
        while i < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        out.append((m.group(1), text[m.end():i - 1]))
    return out


def strip_meson_comments(text):
    return re.sub(r"#[^\n]*", "", text)


def check_meson(root, layers, externs, problems):
    names = {f for f, _ in layers}
    for folder, uses in layers:
        path = os.path.join("src", folder, "meson.build")
        if not os.path.isfile(os.path.join(root, path)):
            problems.append("%s: missing (every folder of src/ names its files and its"
                            " dependencies there)" % path)
            continue
        text = strip_meson_comments(open(os.path.join(root, path), encoding="utf-8").read())
        lists = dep_lists(text)
        if folder not in lists:
            problems.append("%s: no `%s_deps = [...]`: the dependencies its library may use"
                            % (path, folder))
        else:
            got = set()
            for item in lists[folder]:
                if not item.endswith("_dep"):
                    problems.append("%s: %s_deps: %s is not a NAME_dep" % (path, folder, item))
                    continue
                name = item[:-len("_dep")]
                if name not in names and name not in externs:
                    problems.append("%s: %s_deps: %s is neither a folder nor an extern of"
                                    " layers.txt" % (path, folder, item))
                got.add(name)
            want = set(uses)
            for name in sorted(got - want):
                problems.append("%s: %s_deps gives %s_dep, which layers.txt does not let %s use"
                                % (path, folder, name, folder))
            for name in sorted(want - got):
                problems.append("%s: %s_deps lacks %s_dep, which layers.txt says %s uses"
                                % (path, folder, name, folder))
        for f in sorted(os.listdir(os.path.join(root, "src", folder))):
            if f.endswith(".c") and not re.search(r"['\"]%s['\"]" % re.escape(f), text):
                problems.append("%s: does not name src/%s/%s" % (path, folder, f))
    for dirpath, _, filenames in os.walk(os.path.join(root, "src")):
        if "meson.build" not in filenames:
            continue
        path = os.path.relpath(os.path.join(dirpath, "meson.build"), root)
        parts = os.path.dirname(path).split(os.sep)
        folder = parts[1] if len(parts) > 1 else ""  # "": src/meson.build, any folder's list
        text = strip_meson_comments(open(os.path.join(root, path), encoding="utf-8").read())
        for kind, args in target_calls(text):
            m = re.search(r"\bdependencies\s*:\s*(\w+)_deps\b", args)
            if m is None or m.group(1) not in names or (folder and m.group(1) != folder):
                problems.append("%s: a target, %s(), not compiled with `dependencies : %s_deps`"
                                % (path, kind, folder or "FOLDER"))


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: check_layers.py SOURCE_ROOT")
    root = sys.argv[1]
    here = os.path.relpath(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                        "layers.txt"), os.path.abspath(root))
    problems = []
    externs, layers = parse_layers(os.path.join(root, here), problems)
    rank = {f: i for i, (f, _) in enumerate(layers)}
    uses = {f: u for f, u in layers}

    src = os.path.join(root, "src")
    folders = sorted(d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d)))
    for d in folders:
        if d not in rank:
            problems.append("src/%s: a folder that %s does not list" % (d, here))
    for f in rank:
        if f not in folders:
            problems.append("%s: lists %s, which is not a folder of src/" % (here, f))

    files = source_files(root, "src") + source_files(root, "include")
    graph, n_includes = {}, 0
    for rel in files:
        own = folder_of(rel)
        if own is None:
            problems.append("%s: a source file outside the folders of src/" % rel)
            continue
        text = open(os.path.join(root, rel), encoding="utf-8").read()
        for m in INCLUDE_RE.finditer(text):
            n_includes += 1
            no = text.count("\n", 0, m.start()) + 1
            quoted, name = m.group(1) == '"', m.group(2)
            where = "%s:%d: #include %s" % (rel, no, m.group(0).split("include", 1)[1].strip())
            target = resolve(root, rel, name, quoted)
            if target is None:
                ext = extern_of(name, externs)
                if quoted:
                    problems.append("%s names no file of src/ or include/" % where)
                elif ext is not None and own == "":
                    problems.append("%s: the public API may not include %s" % (where, ext))
                elif ext is not None and ext not in uses.get(own, ()):
                    problems.append("%s: %s is a header of %s, which %s does not use (%s: %s: %s)"
                                    % (where, name, ext, own, here, own,
                                       " ".join(uses[own]) if own in rank else "not listed"))
                continue
            graph.setdefault(rel, set()).add(target)
            dest = folder_of(target)
            if dest == "" or dest == own:
                continue
            if own == "":
                problems.append("%s: the public API may not include an internal header" % where)
            elif own not in rank or dest not in rank:
                continue  # reported above as a folder missing from layers.txt
            elif rank[dest] > rank[own]:
                problems.append("%s: %s points up, from %s to %s, a layer above it"
                                % (where, target, own, dest))
            elif dest not in uses[own]:
                problems.append("%s: %s is in %s, which %s does not use (%s: %s: %s)"
                                % (where, target, dest, own, here, own, " ".join(uses[own])))
    for cycle in find_cycles(graph):
        problems.append("include circle: %s" % " -> ".join(cycle))
    check_meson(root, layers, externs, problems)

    for p in problems:
        print(p)
    if problems:
        print("%d problem%s with the layers of src/ (%s)" % (len(problems),
              "" if len(problems) == 1 else "s", here))
        return 1
    print("%d folders, %d files, %d includes: every include points down a declared edge, no"
          " include circle, every meson.build agrees with %s" % (len(layers), len(files),
                                                                 n_includes, here))
    return 0


if __name__ == "__main__":
    sys.exit(main())
