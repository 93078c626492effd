#!/usr/bin/env python3
"""Folder-level include loops in the C++ tree.

Each folder is a node; `a -> b` when a file in folder a includes
"b/<file>" (quoted project includes only). A loop is a strongly connected
set of two or more folders: one folder that imports a folder which imports
it back. A test/ folder is a folder of its own (tests include what they
test), and no other folder may include from a test/ folder. Prints every
loop and every such include, with the include that makes each edge; exits 1
when there is one, 0 otherwise.
Usage: folder_loops.py [repo_root]
       folder_loops.py --self-test   (a made-up tree with a loop and a test
                                      include must fail; the fixed one pass)
"""
import os
import re
import sys
import tempfile

ROOTS = ("common", "services", "lamem", "tools", "bench", "tests", "examples")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
SOURCE = (".h", ".cc", ".cpp", ".hpp")


def folder_of(path):
    return os.path.dirname(path)


def is_test(folder):
    return folder.split("/")[-1] == "test" or folder.startswith("tests")


def edges(repo):
    out = {}
    for root in ROOTS:
        for dirpath, _, files in os.walk(os.path.join(repo, root)):
            for f in files:
                if not f.endswith(SOURCE):
                    continue
                full = os.path.join(dirpath, f)
                rel = os.path.relpath(full, repo)
                with open(full, encoding="utf-8", errors="replace") as fh:
                    for n, line in enumerate(fh, 1):
                        m = INCLUDE.match(line)
                        if not m or not os.path.exists(os.path.join(repo, m.group(1))):
                            continue  # generated or system header
                        a, b = folder_of(rel), folder_of(m.group(1))
                        if a != b:
                            out.setdefault(a, {}).setdefault(b, f"{rel}:{n} includes {m.group(1)}")
    return out


def loops(graph):
    """Tarjan's strongly connected components of size > 1."""
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    nodes = set(graph) | {b for v in graph.values() for b in v}

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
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

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return comps


def self_test():
    files = {
        "common/a/x.h": '#include "common/b/y.h"\n',
        "common/b/y.h": '#include "common/a/x.h"\n',
        "common/c/z.h": '#include "common/c/test/t.h"\n',
        "common/c/test/t.h": '#include "common/a/x.h"\n',
    }
    with tempfile.TemporaryDirectory() as d:
        for rel, text in files.items():
            os.makedirs(os.path.dirname(os.path.join(d, rel)), exist_ok=True)
            with open(os.path.join(d, rel), "w") as fh:
                fh.write(text)
        graph = edges(d)
        bad = len(loops(graph)) == 1 and "common/c/test" in graph["common/c"]
        with open(os.path.join(d, "common/b/y.h"), "w") as fh:
            fh.write("")
        os.remove(os.path.join(d, "common/c/z.h"))
        good = not loops(edges(d)) and "common/c" not in edges(d)
    print("self-test:", "ok" if bad and good else "FAILED")
    return 0 if bad and good else 1


def main():
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    repo = sys.argv[1] if len(sys.argv) > 1 else "."
    graph = edges(repo)
    found = loops(graph)
    into_tests = [(a, b, why) for a, v in graph.items() for b, why in v.items() if is_test(b) and not is_test(a)]
    for a, b, why in into_tests:
        print(f"product folder includes a test folder: {a} -> {b}: {why}")
    for comp in found:
        print("loop: " + " <-> ".join(comp))
        for a in comp:
            for b in comp:
                if b in graph.get(a, {}):
                    print(f"  {a} -> {b}: {graph[a][b]}")
    n = sum(len(v) for v in graph.values())
    print(f"{len(graph)} folders, {n} folder edges, {len(found)} loop(s), "
          f"{len(into_tests)} include(s) of a test folder")
    return 1 if found or into_tests else 0


if __name__ == "__main__":
    sys.exit(main())
