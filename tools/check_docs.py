#!/usr/bin/env python3
"""Checks the Markdown docs: every relative link (and #anchor) resolves, and every
`<!-- help:CMD -->` block in docs/guide.md is what `texmap CMD --help` prints now.

    python3 tools/check_docs.py [--texmap PATH] [--fix]

--texmap: the binary (default target/release/texmap, else target/debug/texmap); without one
the help blocks are not checked. --fix rewrites the help blocks from the binary.
Exit 0 when everything agrees, 1 otherwise (each problem printed as file:line: message).
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)|<img src=\"([^\"]+)\"")
HELP = re.compile(r"<!-- help:([a-z-]*) -->\n```text\n(.*?)```\n", re.S)


def markdown_files():
    files = [os.path.join(ROOT, "README.md")]
    docs = os.path.join(ROOT, "docs")
    for dirpath, _, names in os.walk(docs):
        files += [os.path.join(dirpath, n) for n in sorted(names) if n.endswith(".md")]
    return files


def slug(heading):
    """GitHub's anchor for a heading: lower case, punctuation but '-' and '_' dropped,
    spaces to '-'."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(path):
    out, seen = set(), {}
    in_code = False
    for line in open(path, encoding="utf-8"):
        if line.startswith("```"):
            in_code = not in_code
        if in_code:
            continue
        m = re.match(r"#+\s+(.*)", line)
        if m:
            a = slug(m.group(1))
            n = seen.get(a, 0)
            seen[a] = n + 1
            out.add(a if n == 0 else f"{a}-{n}")
    return out


def check_links():
    problems = []
    for md in markdown_files():
        in_code = False
        for no, line in enumerate(open(md, encoding="utf-8"), 1):
            if line.startswith("```"):
                in_code = not in_code
            if in_code:
                continue
            for target in (a or b for a, b in LINK.findall(line)):
                if re.match(r"[a-z]+:", target):
                    continue
                path, _, anchor = target.partition("#")
                dest = os.path.normpath(os.path.join(os.path.dirname(md), path)) if path else md
                rel = os.path.relpath(md, ROOT)
                if not os.path.exists(dest):
                    problems.append(f"{rel}:{no}: {target}: no such file")
                elif anchor and dest.endswith(".md") and anchor not in anchors(dest):
                    problems.append(f"{rel}:{no}: {target}: no heading #{anchor}")
    return problems


def help_text(texmap, cmd):
    args = [texmap] + ([cmd] if cmd else []) + ["--help"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("TEXMAP_")}
    env["COLUMNS"] = "100"
    out = subprocess.run(args, capture_output=True, text=True, env=env, check=True).stdout
    return out.replace(texmap, "texmap")


def check_help(texmap, fix):
    guide = os.path.join(ROOT, "docs", "guide.md")
    text = open(guide, encoding="utf-8").read()
    problems = []

    def block(m):
        cmd, have = m.group(1), m.group(2)
        want = help_text(texmap, cmd)
        if have != want:
            no = text[: m.start()].count("\n") + 1
            problems.append(f"docs/guide.md:{no}: the help block of `texmap {cmd}` differs from --help")
        return f"<!-- help:{cmd} -->\n```text\n{want}```\n"

    new = HELP.sub(block, text)
    if fix and new != text:
        open(guide, "w", encoding="utf-8").write(new)
        return []
    return problems


def main():
    argv = sys.argv[1:]
    fix = "--fix" in argv
    texmap = None
    if "--texmap" in argv:
        texmap = os.path.abspath(argv[argv.index("--texmap") + 1])
    else:
        for p in ("target/release/texmap", "target/debug/texmap"):
            if os.path.exists(os.path.join(ROOT, p)):
                texmap = os.path.join(ROOT, p)
                break
    problems = check_links()
    if texmap:
        problems += check_help(texmap, fix)
    else:
        print("no texmap binary: help blocks not checked", file=sys.stderr)
    for p in problems:
        print(p)
    print(f"{len(problems)} problems" if problems else "docs: links and help blocks agree")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
