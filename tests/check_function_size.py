#!/usr/bin/env python3
"""Fail when a C++ function body is longer than a line limit.

    check_function_size.py [--max-lines N] PATH...

Each PATH is a .cpp/.hpp/.h/.cc file or a directory searched for them. For every function body
longer than N lines (default 100) it prints `file:line: N lines: name` and the exit status is 1;
otherwise it prints nothing and exits 0 (2 on a usage error or an unreadable file).

A function's length is counted as clang-tidy's readability-function-size counts it (LineThreshold):
the line of the body's closing brace minus the line of its opening brace, comments and blank lines
included. Lambdas, local classes and nested blocks count as part of the function that encloses
them; a lambda outside any function is a function of its own.

The scan is lexical (the standard library only, no compiler): comments, string and character
literals (raw strings included) and preprocessor lines are blanked first, keeping the line breaks;
then each `{` is classified by the text before it (its head) as a function body, a namespace or
class scope, a statement block, or a braced initializer.
"""

import argparse
import os
import re
import sys

SOURCE_SUFFIXES = (".cpp", ".hpp", ".h", ".cc", ".cxx", ".hh")
# Words that may stand before a `(` without the parenthesis being a function's parameters.
NOT_A_NAME = {
    "if", "for", "while", "switch", "catch", "return", "sizeof", "alignof", "decltype",
    "noexcept", "static_assert", "throw", "new", "delete", "typeid", "alignas", "co_return",
}
# What may follow a function's parameter list before its body.
QUALIFIERS = re.compile(
    r"^(\s*(const|volatile|mutable|override|final|noexcept(\s*\([^()]*\))?|throw\s*\(\s*\)|&&|&))*"
    r"\s*(->.*|:.*|try)?\s*$",
    re.S,
)
SCOPE = re.compile(r"(^|[\s>])(namespace|struct|class|union|enum)\b|^extern\s*\"\"\s*$")
STATEMENT_TAIL = re.compile(r"(^|[^\w])(else|do|try)\s*$|:\s*$")
IDENT_BEFORE = re.compile(r"(~?[A-Za-z_]\w*(\s*::\s*~?[A-Za-z_]\w*)*|operator\s*[^\w\s(]*(\(\))?)\s*$")


def blank(text, start, end, out):
    """Replace text[start:end] with spaces in out, keeping newlines."""
    for k in range(start, end):
        if text[k] != "\n":
            out[k] = " "


def strip_source(src):
    """The source with comments, literals and preprocessor lines blanked, same length and lines."""
    out = list(src)
    i, n = 0, len(src)
    line_start = True  # only whitespace since the last newline
    while i < n:
        c = src[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if line_start and c == "#":  # a preprocessor directive, with its continuation lines
            j = i
            while j < n and not (src[j] == "\n" and src[j - 1] != "\\"):
                if src.startswith("/*", j):
                    k = src.find("*/", j + 2)
                    j = n if k < 0 else k + 2
                    continue
                j += 1
            blank(src, i, j, out)
            i = j
            continue
        if not c.isspace():
            line_start = False
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            blank(src, i, j, out)
            i = j
            continue
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            blank(src, i, j, out)
            i = j
            continue
        raw = re.match(r'(u8|u|U|L)?R"([^()\\\s]{0,16})\(', src[i:i + 24])
        if raw and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            close = ")" + raw.group(2) + '"'
            j = src.find(close, i + raw.end())
            j = n if j < 0 else j + len(close)
            blank(src, i + 1, j - 1, out)
            i = j
            continue
        if c == '"' or (c == "'" and not is_digit_separator(src, i)):
            j = i + 1
            while j < n and src[j] != c and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            j = min(j + 1, n)
            blank(src, i + 1, j - 1, out)
            i = j
            continue
        i += 1
    return "".join(out)


def is_digit_separator(src, i):
    """True if the quote at src[i] separates digits of a number literal (1'000'000)."""
    j = i
    while j > 0 and (src[j - 1].isalnum() or src[j - 1] in "_'."):
        j -= 1
    return j < i and src[j].isdigit()


def matching_open(head, close):
    """Index of the `(` matching the `)` at head[close], or -1."""
    depth = 0
    for k in range(close, -1, -1):
        if head[k] == ")":
            depth += 1
        elif head[k] == "(":
            depth -= 1
            if depth == 0:
                return k
    return -1


def top_level_groups(head):
    """[(open, close)] of the parenthesised groups at depth 0 of head, in order."""
    groups, depth, open_at = [], 0, -1
    for k, ch in enumerate(head):
        if ch == "(":
            if depth == 0:
                open_at = k
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                groups.append((open_at, k))
            if depth < 0:
                depth = 0
    return groups


def lambda_offset(h):
    """Offset of the `[` of a lambda whose body the head h opens, or -1."""
    tail = h.rstrip()
    close = tail.rfind(")")
    if close >= 0 and QUALIFIERS.match(tail[close + 1:]):
        open_at = matching_open(tail, close)
        if open_at > 0 and tail[:open_at].rstrip().endswith("]"):
            return tail[:open_at].rstrip().rfind("[")
    m = re.search(r"(^|[=(,{\s])\[[^\[\]]*\]\s*(mutable\s*)?$", tail)  # [&] { without parameters
    if m:
        return m.start() + len(m.group(1))
    return -1


def classify(head):
    """(kind, name, name_offset); kind is function, lambda, scope, statement or init."""
    h = re.sub(r"\[\[.*?\]\]", lambda m: " " * len(m.group(0)), head)  # [[attributes]]
    stripped = h.strip()
    if not stripped or STATEMENT_TAIL.search(stripped):
        return ("statement", "", 0)
    at = lambda_offset(h)
    if at >= 0:
        return ("lambda", "lambda", at)
    for open_at, close_at in top_level_groups(h):
        m = IDENT_BEFORE.search(h[:open_at])
        if not m:
            continue
        word = re.sub(r"\s+", "", m.group(1))
        if word.split("::")[-1] in NOT_A_NAME:
            return ("statement", "", 0)
        if QUALIFIERS.match(h[close_at + 1:]):
            return ("function", word, m.start())
    if SCOPE.search(stripped):
        return ("scope", "", 0)
    return ("init", "", 0)


def scan(src):
    """[(length, line, name)] of the outermost function bodies of a source text."""
    s = strip_source(src)
    line_of = []  # line number of each offset, computed lazily by counting
    line = 1
    for ch in s:
        line_of.append(line)
        if ch == "\n":
            line += 1
    results = []
    stack = []  # (kind, name, name_line, open_line, saved_head_start)
    head_start = 0
    for idx, ch in enumerate(s):
        if ch == ";":
            head_start = idx + 1
        elif ch == "{":
            head = s[head_start:idx]
            kind, name, offset = classify(head)
            in_function = any(k in ("function", "lambda") for k, *_ in stack)
            stack.append((kind, name, line_of[head_start + offset] if head else line_of[idx],
                          line_of[idx], head_start, in_function))
            head_start = idx + 1
        elif ch == "}":
            if not stack:
                head_start = idx + 1
                continue
            kind, name, name_line, open_line, saved, nested = stack.pop()
            if kind in ("function", "lambda") and not nested:
                results.append((line_of[idx] - open_line, name_line, name))
            # A braced initializer is part of the expression around it: the head goes on.
            head_start = saved if kind == "init" else idx + 1
    return results


def source_files(paths):
    for p in paths:
        if os.path.isdir(p):
            for dirpath, dirnames, filenames in os.walk(p):
                dirnames.sort()
                for f in sorted(filenames):
                    if f.endswith(SOURCE_SUFFIXES):
                        yield os.path.join(dirpath, f)
        else:
            yield p


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-lines", type=int, default=100, help="longest allowed body (default 100)")
    ap.add_argument("paths", nargs="+", help="files or directories to scan")
    args = ap.parse_args(argv)
    offenders = 0
    for path in source_files(args.paths):
        try:
            with open(path, encoding="utf-8", errors="replace") as f:
                src = f.read()
        except OSError as e:
            print(f"{path}: cannot read: {e.strerror}", file=sys.stderr)
            return 2
        for length, line, name in scan(src):
            if length > args.max_lines:
                print(f"{path}:{line}: {length} lines: {name}")
                offenders += 1
    return 1 if offenders else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
