#!/usr/bin/env python3
"""Checks the installed fitter headers (fitter/package): every #include of every header under
INCLUDE_DIR/carm/fit/ must resolve inside the installed tree ("carm/..." under INCLUDE_DIR)
or name a standard C/C++ header or one of the public dependencies' (<Eigen/...>,
<opencv2/...>, <cjson/...>). A quoted include of a source-tree path ("model/model.hpp") is
the clash the install's rewriting exists to prevent, and fails here.

Usage: check_installed_headers.py INCLUDE_DIR   (exit 0 clean, 1 violations, 2 usage)
       check_installed_headers.py --self-test   (the check against trees it must pass / fail)
"""
import os
import re
import sys
import tempfile

INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
DEPENDENCY_PREFIXES = ("Eigen/", "opencv2/", "cjson/")
STANDARD = set("""
algorithm any array atomic bitset cassert cctype cerrno cfloat charconv chrono cinttypes
climits cmath complex condition_variable cstddef cstdint cstdio cstdlib cstring ctime
deque exception filesystem fstream functional future initializer_list iomanip ios iosfwd
iostream istream iterator limits list locale map memory mutex new numeric optional ostream
queue random ratio regex set shared_mutex sstream stack stdexcept streambuf string
string_view system_error thread tuple type_traits typeindex typeinfo unordered_map
unordered_set utility valarray variant vector
assert.h math.h stddef.h stdint.h stdio.h stdlib.h string.h
""".split())


def violations(include_dir):
    """(header, line, include, why) for each include that does not resolve as required."""
    root = os.path.join(include_dir, "carm", "fit")
    found = []
    if not os.path.isdir(root):
        return [(root, 0, "", "no installed fitter headers (carm/fit/ is missing)")]
    for d, _, files in sorted(os.walk(root)):
        for f in sorted(files):
            path = os.path.join(d, f)
            for lineno, text in enumerate(open(path, encoding="utf-8"), 1):
                m = INCLUDE_RE.match(text)
                if not m:
                    continue
                quoted, name = m.group(1) == '"', m.group(2)
                if quoted:
                    if not name.startswith("carm/"):
                        found.append((path, lineno, name, "a quoted include outside carm/"))
                    elif not os.path.isfile(os.path.join(include_dir, name)):
                        found.append((path, lineno, name, "not in the installed tree"))
                elif name not in STANDARD and not name.startswith(DEPENDENCY_PREFIXES):
                    found.append((path, lineno, name,
                                  "neither a standard header nor Eigen, OpenCV or cJSON"))
    return found


def self_test():
    """A good tree passes; each kind of bad include fails."""
    cases = {
        "good": ('#include "carm/fit/model/model.hpp"\n#include <Eigen/Core>\n#include <vector>\n', 0),
        "source path": ('#include "model/model.hpp"\n', 1),
        "missing": ('#include "carm/fit/model/gone.hpp"\n', 1),
        "other library": ('#include <boost/optional.hpp>\n', 1),
    }
    failed = 0
    for name, (text, want) in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            model = os.path.join(tmp, "carm", "fit", "model")
            os.makedirs(model)
            open(os.path.join(model, "model.hpp"), "w").write("#include <cmath>\n")
            open(os.path.join(model, "user.hpp"), "w").write(text)
            got = len(violations(tmp))
            verdict = "ok" if got == want else "WRONG"
            failed += got != want
            print(f"self-test {name}: {got} violation(s), expected {want}: {verdict}")
    return 1 if failed else 0


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[-2], file=sys.stderr)
        return 2
    if sys.argv[1] == "--self-test":
        return self_test()
    found = violations(sys.argv[1])
    for path, lineno, name, why in found:
        print(f"{path}:{lineno}: #include {name}: {why}")
    n = sum(len(fs) for _, _, fs in os.walk(os.path.join(sys.argv[1], "carm", "fit")))
    print(f"installed headers: {n} under carm/fit/, {len(found)} bad include(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
