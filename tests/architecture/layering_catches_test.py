#!/usr/bin/env python3
"""layering_test.py must fail on a broken tree: each case copies fitter/, tools/, include/
and docs/architecture.md to a temporary folder, breaks one thing and expects exit 1 with
the violation named (kind, target, file:line). The clean copy must pass first."""
import os
import shutil
import subprocess
import sys
import tempfile

from catches import verdict

HERE = os.path.dirname(os.path.abspath(__file__))
CHECK = os.path.join(HERE, "layering_test.py")


def edit(root, rel, old, new):
    path = os.path.join(root, rel)
    text = open(path, encoding="utf-8").read()
    if old not in text:
        raise SystemExit(f"layering_catches: {rel} no longer holds {old!r}; update this case")
    open(path, "w", encoding="utf-8").write(text.replace(old, new, 1))


CASES = [
    ("a dropped link",
     [("fitter/init/CMakeLists.txt", "carm_model carm_dataset Eigen3::Eigen",
       "carm_model Eigen3::Eigen")],
     ["unlinked", "carm_init", "fitter/init/initialize.hpp:15", "carm_dataset"]),
    ("a PUBLIC link made PRIVATE",
     [("fitter/dataset/CMakeLists.txt", "PUBLIC Eigen3::Eigen carm_geometry carm_util PRIVATE cjson",
       "PUBLIC Eigen3::Eigen carm_geometry PRIVATE carm_util cjson")],
     ["unlinked", "carm_dataset", "fitter/dataset/dataset_json.hpp:9", "link it PUBLIC"]),
    ("a dead link",
     [("fitter/solve/CMakeLists.txt", "PUBLIC Eigen3::Eigen)", "PUBLIC Eigen3::Eigen carm_util)")],
     ["dead", "carm_solve", "fitter/solve/CMakeLists.txt:6", "carm_util"]),
    ("an include from a lower layer",
     [("fitter/geometry/geometry.cpp", "\n", '\n#include "model/model.hpp"\n'),
      ("fitter/geometry/CMakeLists.txt", "PUBLIC Eigen3::Eigen)", "PUBLIC Eigen3::Eigen carm_model)")],
     ["layer", "carm_geometry", "fitter/geometry/geometry.cpp:2", "layer 0", "layer 1"]),
    ("a fitter module that uses the simulator (tools/ is above every fitter layer)",
     [("fitter/truth/truth.cpp", "\n", '\n#include "sim/sim.hpp"\n'),
      ("fitter/truth/CMakeLists.txt", "PRIVATE cjson carm_json)", "PRIVATE cjson carm_json carm_sim)")],
     ["layer", "carm_truth", "fitter/truth/truth.cpp:2", "layer 3", "of carm_sim, layer 4"]),
    ("a dropped link that only a target_sources file needs",
     [("fitter/board/CMakeLists.txt", "carm_util\n                      carm_geometry)",
       "carm_util)")],
     ["unlinked", "carm_board", "fitter/board/dewarp_plate.cpp:11", "carm_geometry"]),
    ("a dead link with a comment saying why (passes)",
     [("fitter/solve/CMakeLists.txt", "PUBLIC Eigen3::Eigen)",
       "PUBLIC Eigen3::Eigen carm_util)  # carm_util: a symbol used through another header")],
     None),
    ("a uses column the sources contradict",
     [("docs/architecture.md", "| model, dataset, json, util |", "| model, dataset, util |")],
     ["docs", "`truth`", "['dataset', 'json', 'model', 'util']"]),
    ("a layer table the docs do not give",
     [("docs/architecture.md", "| 2 | `solve` |", "| 1 | `solve` |")],
     ["docs", "('solve', 1)"]),
]


def run(root):
    p = subprocess.run([sys.executable, CHECK, root], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def main():
    src = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", ".."))
    failures = 0
    with tempfile.TemporaryDirectory(prefix="carm_layering_") as tmp:
        for name, edits, expect in [("the clean tree", [], None)] + CASES:
            # expect None: the check must pass; else one output line must hold every piece
            root = os.path.join(tmp, "tree")
            shutil.rmtree(root, ignore_errors=True)
            for d in ("fitter", "tools", "include"):
                shutil.copytree(os.path.join(src, d), os.path.join(root, d),
                                ignore=shutil.ignore_patterns(".venv", "__pycache__"))
            os.makedirs(os.path.join(root, "docs"))
            shutil.copy(os.path.join(src, "docs", "architecture.md"), os.path.join(root, "docs"))
            for rel, old, new in edits:
                edit(root, rel, old, new)
            rc, out = run(root)
            failures += not verdict(name, rc, out, expect)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
