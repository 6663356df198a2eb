#!/usr/bin/env python3
"""placement_test.py must fail on a misplaced tree: each case copies tests/ to a temporary
folder, breaks one thing and expects exit 1 with the problem named. The clean copy first."""
import os
import shutil
import subprocess
import sys
import tempfile

from catches import verdict

HERE = os.path.dirname(os.path.abspath(__file__))
CHECK = os.path.join(HERE, "placement_test.py")

CASES = [
    ("a module's test in another module's folder (json_strict_test in tests/dataset)",
     [("move", "tests/json/json_strict_test.cpp", "tests/dataset/json_strict_test.cpp")],
     ["tests/dataset/json_strict_test.cpp", "includes no dataset/ header", "tests json"]),
    ("a module without a test folder",
     [("remove", "tests/model", None)],
     ["tests/model/CMakeLists.txt: missing"]),
    ("a test folder that is never built",
     [("edit", "tests/CMakeLists.txt", "add_subdirectory(board)")],
     ["no add_subdirectory(board)"]),
    ("the other naming scheme",
     [("move", "tests/solve/block_lm_test.cpp", "tests/solve/test_block_lm.cpp")],
     ["tests/solve/test_block_lm.cpp", "not named X_test.cpp"]),
]


def main():
    src = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", ".."))
    failures = 0
    with tempfile.TemporaryDirectory(prefix="carm_test_placement_") as tmp:
        for name, edits, expect in [("the clean tree", [], None)] + CASES:
            root = os.path.join(tmp, "tree")
            shutil.rmtree(root, ignore_errors=True)
            shutil.copytree(os.path.join(src, "tests"), os.path.join(root, "tests"),
                            ignore=shutil.ignore_patterns("__pycache__"))
            for op, a, b in edits:
                pa = os.path.join(root, a)
                if op == "move":
                    os.rename(pa, os.path.join(root, b))
                elif op == "remove":
                    shutil.rmtree(pa)
                else:   # drop the line holding b
                    lines = open(pa, encoding="utf-8").read().splitlines(True)
                    kept = [ln for ln in lines if b not in ln]
                    if len(kept) == len(lines):
                        raise SystemExit(f"placement_catches: {a} no longer holds {b!r}")
                    open(pa, "w", encoding="utf-8").writelines(kept)
            p = subprocess.run([sys.executable, CHECK, root], capture_output=True, text=True)
            failures += not verdict(name, p.returncode, p.stdout + p.stderr, expect)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
