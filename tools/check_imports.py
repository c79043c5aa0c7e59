#!/usr/bin/env python3
"""Checks texmap's module layering: no import runs upward and no cycle among src's top
modules or among the cli/ subcommands.

It reads every src/**/*.rs, takes each `use crate::...` (braced groups too) and each
`crate::x::` path in code (comments and strings left out), and builds the graph of top modules
(`src/<name>.rs` or `src/<name>/`) and of cli/ submodules (`cli::<name>`). An edge from a module
to one of a higher layer, or one that closes a cycle, fails the check: exit 1, each edge named
with the file and line that makes it. Stdlib only; run from anywhere:
`python3 tools/check_imports.py [--graph]` (`--graph` also prints every edge).

The layers, lowest first (a module may import its own layer's and lower ones'; a cycle within
a layer still fails). The inputs lie below params: the shared descriptions name meshes and
textures (docs/architecture.md's data flow, read against the code).
  0 budget                      the memory budget (plain numbers; every allocation asks it)
  1 mesh points texture         the inputs
  2 params                      the shared #[repr(C)] descriptions
  3 tangent scene               what is built from inputs and params: tangent frames, scene
                                files (glTF, OBJ + MTL) into meshes and materials
  4 reference                   the CPU references (never the GPU)
  5 shader                      glslang and reflection
  6 gpu                         the Vulkan host and the ops (gpu::ops)
  7 compare                     metrics, tolerances, checks
  8 pair                        a GPU op and its reference on the same inputs
  9 cases                       the registry of named cases
 10 conformance                 the runner over the registry
 11 testing                     test-suite helpers
 12 bench demo cli              the binary's modules: they call pairs, never cases, and never
                                one another except as ALLOWED says
The exceptions, allowed by name (ALLOWED): `cli::conformance` and `cli::watch` run the registry,
so they take `cases` (its registry and runner) as well as `conformance`; `cli::bench` and
`cli::demo` run the binary's own bench and demo. Within cli/, `mod.rs` (the dispatcher, node
`cli`) may import every subcommand and each may import its shared flags and helpers back; the
subcommands (`cli::<name>`) must not form a cycle among themselves.
Test modules (`#[cfg(test)] mod ... { }`) are left out: a unit test may use a higher layer's
harness (as the references' tests hold their bounds with compare's), the shipped code may not.
"""
import os
import re
import sys

LAYERS = [
    ["budget"],
    ["mesh", "points", "texture"],
    ["params"],
    ["tangent", "scene"],
    ["reference"],
    ["shader"],
    ["gpu"],
    ["compare"],
    ["pair"],
    ["cases"],
    ["conformance"],
    ["testing"],
    ["bench", "demo", "cli"],
]
RANK = {m: i for i, layer in enumerate(LAYERS) for m in layer}
BINARY = {"bench", "demo", "cli"}
# (from, to): edges allowed although the layers forbid them. Node names: a top module, or
# `cli::<sub>` for a cli/ submodule.
ALLOWED = {
    # `texmap conformance` and `texmap watch` run the registry: its cases and its runner.
    ("cli::conformance", "cases"),
    ("cli::watch", "cases"),
    # `texmap shaders --cases PATTERN` runs the cases a shader serves, on the edited shader.
    ("cli::shaders", "cases"),
    # `texmap bench` and `texmap demo` are the binary's bench and demo.
    ("cli::bench", "bench"),
    ("cli::demo", "demo"),
}

SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")


def strip(text):
    """The code of a Rust file without comments, strings and char literals (lines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and not (
            i and (text[i - 1].isalnum() or text[i - 1] == "_")
        ):
            m = re.match(r'r(#*)"', text[i:])
            close = '"' + m.group(1)
            j = text.find(close, i + len(m.group(0)))
            j = n if j < 0 else j + len(close)
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append("\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4] + "  "):
            m = re.match(r"'(\\[^']*|[^\\'])'", text[i:])
            i += len(m.group(0)) if m else 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def drop_tests(code):
    """`code` without its `#[cfg(test)] mod name { ... }` blocks (lines kept)."""
    out, pos = [], 0
    for m in re.finditer(r"#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+\w+\s*\{", code):
        if m.start() < pos:
            continue
        depth, j = 1, m.end()
        while j < len(code) and depth:
            depth += (code[j] == "{") - (code[j] == "}")
            j += 1
        out.append(code[pos:m.start()])
        out.append("\n" * code.count("\n", m.start(), j))
        pos = j
    out.append(code[pos:])
    return "".join(out)


def node_of(rel):
    """The graph node of a file under src/: its top module, or `cli::<sub>` inside cli/."""
    parts = rel.replace(os.sep, "/").split("/")
    top = parts[0][:-3] if parts[0].endswith(".rs") else parts[0]
    if top == "cli" and len(parts) > 1 and parts[1] != "mod.rs":
        return "cli::" + parts[1][:-3]
    return top


def targets(code):
    """(line, path) of every `crate::` path in `code`, braced `use` groups expanded."""
    found = []
    for m in re.finditer(r"\buse\s+crate::((?:[^;{}]|\{[^;]*?\})*?);", code, re.S):
        line = code.count("\n", 0, m.start()) + 1
        for path in expand(m.group(1)):
            found.append((line, path))
    for m in re.finditer(r"(?<![\w:])crate::(\w+)(?:::(\w+))?", code):
        line = code.count("\n", 0, m.start()) + 1
        found.append((line, m.group(1) + ("::" + m.group(2) if m.group(2) else "")))
    return found


def expand(tree):
    """The paths of a `use` tree: `a::{b, c::{d}}` gives `a::b`, `a::c::d`."""
    tree = re.sub(r"\s+", "", tree)
    m = re.match(r"^([\w:]*?)(?:::)?\{(.*)\}$", tree)
    if not m:
        return [tree]
    prefix, inner = m.group(1), m.group(2)
    items, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    if cur:
        items.append(cur)
    out = []
    for item in items:
        for p in expand(item):
            out.append(prefix + ("::" + p if prefix and p != "self" else "") if p != "self" else prefix)
    return out


def target_node(path):
    parts = path.split("::")
    if parts[0] == "cli" and len(parts) > 1 and parts[1] not in ("self",):
        return "cli::" + parts[1]
    return parts[0]


def edges():
    """{(from, to): [(file, line), ...]} over every file under src/."""
    found = {}
    for root, _, files in os.walk(SRC):
        for f in sorted(files):
            if not f.endswith(".rs"):
                continue
            path = os.path.join(root, f)
            rel = os.path.relpath(path, SRC)
            if rel in ("lib.rs", "main.rs"):
                continue  # the crate roots declare the modules; they import none
            src = node_of(rel)
            with open(path, encoding="utf-8") as fh:
                code = drop_tests(strip(fh.read()))
            for line, p in targets(code):
                dst = target_node(p)
                if dst == src or dst not in RANK and not dst.startswith("cli::"):
                    continue
                where = found.setdefault((src, dst), [])
                if (os.path.join("src", rel), line) not in where:
                    where.append((os.path.join("src", rel), line))
    return found


def rank(node):
    return RANK[node.split("::")[0]]


def check(found):
    problems = []
    for (a, b), where in sorted(found.items()):
        if (a, b) in ALLOWED:
            continue
        ra, rb = rank(a), rank(b)
        top_a, top_b = a.split("::")[0], b.split("::")[0]
        if top_a == top_b:
            continue  # within cli/: the cycle check below
        if rb > ra:
            problems.append(f"upward import {a} -> {b} (layer {ra} imports layer {rb})")
        elif top_b == "cases" and top_a in BINARY:
            problems.append(f"{a} -> cases: the binary's modules call pairs, not cases")
        elif top_a in BINARY and top_b in BINARY:
            problems.append(f"{a} -> {b}: cli, bench and demo never import one another")
        else:
            continue
        problems[-1] += " at " + ", ".join(f"{f}:{l}" for f, l in where[:3]) + (
            f" (+{len(where) - 3} more)" if len(where) > 3 else ""
        )
    # Cycles: among top modules (cli/ as one node) and among cli/ submodules.
    for level in ("top", "cli"):
        graph = {}
        for (a, b), where in found.items():
            if level == "top":
                a2, b2 = a.split("::")[0], b.split("::")[0]
            else:
                if not (a.startswith("cli::") and b.startswith("cli::")):
                    continue
                a2, b2 = a, b
            if a2 != b2:
                graph.setdefault(a2, {}).setdefault(b2, where)
        for cycle in cycles(graph):
            steps = []
            for x, y in zip(cycle, cycle[1:]):
                f, l = graph[x][y][0]
                steps.append(f"{x} -> {y} ({f}:{l})")
            problems.append("cycle: " + ", ".join(steps))
    return problems


def cycles(graph):
    """One cycle per strongly connected component of more than one node (Tarjan)."""
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, {})):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    out = []
    for comp in comps:
        # A shortest cycle through the component's first node, by breadth-first search.
        start, members = comp[0], set(comp)
        prev, queue, end = {}, [start], None
        while queue and end is None:
            nxt = []
            for v in queue:
                for w in sorted(graph.get(v, {})):
                    if w == start:
                        end = v
                        break
                    if w in members and w not in prev:
                        prev[w] = v
                        nxt.append(w)
                if end is not None:
                    break
            queue = nxt
        path, u = [start], end
        while u != start:
            path.append(u)
            u = prev[u]
        path.append(start)
        out.append(path[:1] + path[1:-1][::-1] + [start])
    return out


def main():
    found = edges()
    if "--graph" in sys.argv[1:]:
        for (a, b), where in sorted(found.items()):
            print(f"{a} -> {b}  ({len(where)}: {where[0][0]}:{where[0][1]})")
    problems = check(found)
    for p in problems:
        print("check_imports: " + p)
    if problems:
        print(f"check_imports: {len(problems)} problem(s)")
        return 1
    print(f"check_imports: {len(found)} edges between modules, no upward import, no cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
