#!/usr/bin/env python3
"""Checks that lib/'s modules include one another in one direction only.

The order (docs/design.md, "Modules"), lowest first:

    core < control < robot < perception < io < render < sim < bench

A file of module M (lib/include/unveil/M/ or lib/src/M/) may include a project header of module N
only when N comes before M or is M. The Eigen-only target unveil::control (lib/CMakeLists.txt: core
and control, without control/prune*) may include, besides the standard library, only Eigen and its
own headers. Prints one line per violation, `file:line: includes "header" (M may not reach N)`, and
exits 1 when there is any.

--plant FILE:HEADER checks as if FILE had one more `#include "HEADER"` line (`#include <HEADER>`
when HEADER is written <...>), to show that the check fails on a back-include without touching the
tree.
"""
import argparse
import os
import re
import sys

ORDER = ["core", "control", "robot", "perception", "io", "render", "sim", "bench"]
RANK = {m: i for i, m in enumerate(ORDER)}
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
# The C++ standard library and the C headers it names: what an Eigen-only file may include.
STD_HEADER = re.compile(r"^(c[a-z]+|[a-z_]+)$")


def module_of(rel):
    """The module of a path relative to lib/ (None outside the modules)."""
    parts = rel.split("/")
    if parts[0] == "include" and len(parts) > 3 and parts[1] == "unveil":
        return parts[2]
    if parts[0] == "src" and len(parts) > 2:
        return parts[1]
    return None


def in_control_target(rel):
    """Whether a file of lib/ is built into (or is a header of) the Eigen-only unveil::control."""
    name = os.path.basename(rel)
    mod = module_of(rel)
    if mod == "core":
        return name.startswith("error.")
    return mod == "control" and not name.startswith("prune")


def project_path(lib, header, including_rel):
    """The path relative to lib/ of a project header a quoted include names ("unveil/M/x.hpp", or
    relative to the including file: "../M/x.hpp", "x.hpp"); None for a header outside lib/."""
    if header.startswith("unveil/"):
        rel = os.path.join("include", header)
    else:
        rel = os.path.normpath(os.path.join(os.path.dirname(including_rel), header))
    return rel if os.path.isfile(os.path.join(lib, rel)) or header.startswith("unveil/") else None


def check_file(lib, rel, extra):
    problems = []
    mod = module_of(rel)
    if mod is None:
        return problems
    if mod not in RANK:
        return ["lib/%s:1: module %s is not in the documented order %s" % (rel, mod, " < ".join(ORDER))]
    with open(os.path.join(lib, rel), encoding="utf-8") as f:
        lines = f.read().split("\n")
    lines += ["#include " + (h if h.startswith("<") else '"%s"' % h) for h in extra]
    for number, line in enumerate(lines, 1):
        m = INCLUDE.match(line)
        if not m:
            continue
        quote, header = m.groups()
        target_rel = project_path(lib, header, rel) if quote == '"' else None
        if target_rel is not None:
            target = module_of(target_rel)
            if target not in RANK or RANK[target] > RANK[mod]:
                problems.append('lib/%s:%d: includes "%s" (%s may not reach %s)' % (rel, number, header, mod, target))
                continue
        if in_control_target(rel):
            ok = (target_rel is not None and in_control_target(target_rel)) or (
                quote == "<" and (STD_HEADER.match(header) or header.startswith("Eigen/")))
            if not ok:
                problems.append('lib/%s:%d: includes %s%s%s (unveil::control links Eigen only)'
                                % (rel, number, quote, header, ">" if quote == "<" else '"'))
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lib", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lib"))
    ap.add_argument("--plant", action="append", default=[], metavar="FILE:HEADER")
    args = ap.parse_args()
    lib = os.path.normpath(args.lib)
    planted = {}
    for p in args.plant:
        path, _, header = p.partition(":")
        rel = os.path.relpath(os.path.normpath(path), "lib") if not os.path.isabs(path) else os.path.relpath(path, lib)
        planted.setdefault(rel, []).append(header)
    problems, files = [], 0
    for root in ("include", "src"):
        for dirpath, _, names in os.walk(os.path.join(lib, root)):
            for name in sorted(names):
                if name.endswith((".hpp", ".cpp", ".h")):
                    rel = os.path.relpath(os.path.join(dirpath, name), lib)
                    problems += check_file(lib, rel, planted.get(rel, []))
                    files += 1
    for line in problems:
        print(line)
    print("%d files, %d violations of %s" % (files, len(problems), " < ".join(ORDER)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
