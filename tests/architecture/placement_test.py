#!/usr/bin/env python3
"""Tests sit where docs/architecture.md says (issue 13): one folder per fitter module,
tests/<module>/, registered in tests/CMakeLists.txt; in it, each GoogleTest file includes a
header of that module (a test of another module belongs in that module's folder); and every
GoogleTest file in tests/ is named X_test.cpp.

Reports each problem naming the file. Usage: placement_test.py [repo_root]
(exit 0 clean, 1 problems, 2 usage)
"""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from layering_test import LAYERS  # noqa: E402  the module list the layering check holds

GTEST_RE = re.compile(r"^\s*TEST(_F|_P)?\s*\(", re.M)
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*"([a-z_0-9]+)/', re.M)
SUBDIR_RE = re.compile(r"^\s*add_subdirectory\s*\(\s*([a-z_0-9]+)", re.M)


def problems(root):
    tests = os.path.join(root, "tests")
    registered = set(SUBDIR_RE.findall(open(os.path.join(tests, "CMakeLists.txt")).read()))
    out = []
    for module in sorted(LAYERS):
        folder = os.path.join(tests, module)
        if not os.path.isfile(os.path.join(folder, "CMakeLists.txt")):
            out.append(f"tests/{module}/CMakeLists.txt: missing: fitter/{module} has no test "
                       "folder")
        elif module not in registered:
            out.append(f"tests/CMakeLists.txt: no add_subdirectory({module}): "
                       f"tests/{module} is never built")
    for d, subdirs, files in os.walk(tests):
        subdirs[:] = sorted(s for s in subdirs if s != "__pycache__")
        for f in sorted(files):
            if not f.endswith(".cpp"):
                continue
            path = os.path.join(d, f)
            text = open(path, encoding="utf-8", errors="replace").read()
            if not GTEST_RE.search(text):
                continue   # a helper or a C driver: not a GoogleTest file
            rel = os.path.relpath(path, root)
            if not f.endswith("_test.cpp"):
                out.append(f"{rel}: holds GoogleTest tests but is not named X_test.cpp")
            folder = os.path.relpath(d, tests).split(os.sep)[0]
            if folder in LAYERS:
                used = set(INCLUDE_RE.findall(text))
                if folder not in used:
                    owners = sorted(used & set(LAYERS))
                    out.append(f"{rel}: in tests/{folder} but includes no {folder}/ header "
                               f"(it tests {', '.join(owners) or 'no fitter module'}): move it "
                               "to that module's folder")
    return out


def main():
    if len(sys.argv) > 2:
        print("usage: placement_test.py [repo_root]", file=sys.stderr)
        return 2
    root = os.path.abspath(sys.argv[1] if len(sys.argv) == 2 else
                           os.path.join(os.path.dirname(__file__), "..", ".."))
    if not os.path.isfile(os.path.join(root, "tests", "CMakeLists.txt")):
        print(f"placement: {root} has no tests/CMakeLists.txt; pass the repository root",
              file=sys.stderr)
        return 2
    found = problems(root)
    for p in found:
        print(p)
    if found:
        print(f"placement: {len(found)} problem(s)")
        return 1
    print(f"placement: {len(LAYERS)} module folders, every GoogleTest file placed and named")
    return 0


if __name__ == "__main__":
    sys.exit(main())
