#!/usr/bin/env python3
"""Checks the code shape docs/architecture.md promises (issue 14), for CI:

  * no function body over MAX_FUNCTION_LINES lines in include/ src/ apps/ (lambdas count
    towards the function that holds them), except those listed in TABLE_LIKE with a reason;
  * apps/ (the CLI) at most MAX_APP_LINES lines in all.

A light C++ scanner, not a compiler: comments, string and character literals (raw strings
included) are blanked, then a '{' opens a function body when the text since the previous
';', '{' or '}' holds a ')' and is not a class, struct, union, enum or namespace head, nor an
initialiser ('= {'). Good enough for this code base's clang-formatted style.

  python3 scripts/check-code-shape.py            # exit 1 and a list on any violation
  python3 scripts/check-code-shape.py --report   # the longest functions, and apps/ size
"""
import os
import re
import sys

MAX_FUNCTION_LINES = 150
# About 600 lines per command family (sync + net, cloud, depth, laser, calib): issue 14 brought
# five families to 2 880 lines; calib's seven commands added about 600.
MAX_APP_LINES = 4000
ROOTS = ("include", "src", "apps")
# Parsers whose body is a table of cases, allowed to be longer: "path:function" -> reason.
TABLE_LIKE = {}


def blank(src):
    out, i, n = [], 0, len(src)
    while i < n:
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
        elif src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
        elif src.startswith('R"', i) and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            m = re.match(r'R"([^(]*)\(', src[i:])
            end = src.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
        elif src[i] in "\"'" and not (src[i] == "'" and i > 0 and src[i - 1].isalnum()):
            q, j = src[i], i + 1
            while j < n and src[j] != q and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            j += 1
        else:
            out.append(src[i])
            i += 1
            continue
        out.append(re.sub(r"[^\n]", " ", src[i:j]))
        i = j
    return "".join(out)


HEAD_SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$")


def functions(path):
    text = blank(open(path, encoding="utf-8", errors="replace").read())
    stack, last, found = [], 0, []
    for i, c in enumerate(text):
        if c == "{":
            head = text[last:i]
            if any(kind == "fn" for kind, _, _ in stack):
                kind = "block"
            elif HEAD_SCOPE.search(head) or re.search(r'extern\s*$', head):
                kind = "scope"
            elif ")" in head and not re.search(r"=\s*$", head):
                kind = "fn"
            else:
                kind = "block"
            name = re.sub(r"\s+", " ", head).strip()
            m = re.search(r"([~\w:<>]+)\s*\(", name)
            stack.append((kind, text.count("\n", 0, i) + 1, m.group(1) if m else name[-60:]))
            last = i + 1
        elif c == "}":
            if stack:
                kind, line, name = stack.pop()
                if kind == "fn":
                    found.append((text.count("\n", 0, i) + 1 - line + 1, line, name))
            last = i + 1
        elif c == ";":
            last = i + 1
    return found


def main():
    report = "--report" in sys.argv
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    os.chdir(root)
    failures, longest, app_lines = [], [], 0
    for top in ROOTS:
        for dirpath, _, files in os.walk(top):
            for f in sorted(files):
                path = os.path.join(dirpath, f)
                if top == "apps":
                    app_lines += sum(1 for _ in open(path, encoding="utf-8", errors="replace"))
                if not f.endswith((".cpp", ".hpp")):
                    continue
                for length, line, name in functions(path):
                    longest.append((length, f"{path}:{line}", name))
                    if length > MAX_FUNCTION_LINES and f"{path}:{name}" not in TABLE_LIKE:
                        failures.append(f"{path}:{line}: {name} is {length} lines "
                                        f"(limit {MAX_FUNCTION_LINES})")
    if app_lines > MAX_APP_LINES:
        failures.append(f"apps/ is {app_lines} lines (limit {MAX_APP_LINES})")
    if report:
        for length, where, name in sorted(longest, reverse=True)[:15]:
            print(f"{length:5d}  {where}  {name}")
        print(f"apps/: {app_lines} lines (limit {MAX_APP_LINES})")
    for f in failures:
        print(f"check-code-shape: {f}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
