#!/usr/bin/env python3
"""The layering the build enforces (issue 13): each target links exactly what it includes,
and no fitter module includes a module above it (docs/architecture.md, "The modules").

Reads the CMakeLists.txt files under fitter/ and tools/ (add_library, add_executable,
target_sources, target_include_directories, target_link_libraries) and every project
#include "..." of each target's sources and own headers, then reports, naming file and line:
  (a) unlinked: a target includes a module's header without linking that module's library,
      directly or through a PUBLIC dependency; a header another target includes (a public
      header) needs the module it includes linked PUBLIC, or its users get the include alone;
  (b) layer:    a fitter module includes a module in a higher layer (tools are above all);
  (c) dead:     a target links a project library it never includes, unless a comment on the
      link command (or the comment lines just above it) names that library and says why.
Usage: layering_test.py [repo_root]   (exit 0 clean, 1 violations, 2 usage)
"""
import os
import re
import sys

# The layer table of docs/architecture.md; the test also checks the page says the same.
LAYERS = {
    "geometry": 0, "util": 0, "json": 0,
    "model": 1, "dataset": 1, "imageio": 1, "board": 1,
    "init": 2, "solve": 2, "blob": 2, "detect": 2,
    "calib": 3, "truth": 3, "plot": 3,
}
TOOLS_LAYER = 4   # every target under tools/ is an application above the fitter
RUNTIME = "carm::runtime"  # the C99 runtime (runtime/, include/carm/): depends on nothing
RUNTIME_LAYER = 0

# Known exceptions: (target, included module) -> why. A violation here needs a source
# change, not a link change. None today (dataset_checks.cpp's include of blob.hpp for the
# kBlobMax* limits was the last: they moved to util/blob_limits.hpp).
KNOWN_EXCEPTIONS = {}

SOURCE_EXT = (".cpp", ".cc", ".c")
HEADER_EXT = (".hpp", ".h")
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
VISIBILITY = ("PUBLIC", "PRIVATE", "INTERFACE")


class Target:
    def __init__(self, name, kind, cmake_file, line):
        self.name, self.kind, self.cmake_file, self.line = name, kind, cmake_file, line
        self.dir = os.path.dirname(cmake_file)
        self.sources = []          # absolute paths
        self.include_dirs = []     # absolute paths
        self.links = []            # (name, visibility, cmake_file, line, comment text)
        self.headers = []          # headers owned by this target

    def module(self):
        """The fitter module name (the folder) or None for a tools target."""
        return module_of_dir(self.dir)


ROOT = None


def module_of_dir(d):
    rel = os.path.relpath(d, ROOT).split(os.sep)
    if len(rel) == 2 and rel[0] == "fitter":
        return rel[1]
    return None


def layer_of(target):
    if target.name == RUNTIME:
        return RUNTIME_LAYER
    m = target.module()
    if m is not None:
        return LAYERS.get(m)
    return TOOLS_LAYER


def cmake_commands(path):
    """Yields (command, args, line, comments) of a CMakeLists.txt; comments holds the text
    of the comments inside the command and of the comment block right above it."""
    text = open(path, encoding="utf-8").read()
    i, n, line = 0, len(text), 1
    pending_comments = []   # comment lines directly above the next command
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
            if i < n and text[i] == "\n":
                pending_comments = []   # a blank line ends the comment block
            continue
        if c.isspace():
            i += 1
            continue
        if c == "#":
            j = text.find("\n", i)
            j = n if j < 0 else j
            pending_comments.append(text[i + 1:j])
            i = j
            continue
        m = re.match(r"([A-Za-z_][A-Za-z0-9_]*)\s*\(", text[i:])
        if not m:
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        cmd, start_line = m.group(1).lower(), line
        i += m.end()
        args, comments, depth, tok = [], list(pending_comments), 1, ""
        while i < n and depth > 0:
            c = text[i]
            if c == '"':
                j = text.find('"', i + 1)
                tok += text[i + 1:j]
                line += text[i:j].count("\n")
                i = j + 1
                continue
            if c == "#":
                j = text.find("\n", i)
                comments.append(text[i + 1:j])
                i = j
                continue
            if c == "(":
                depth += 1
            elif c == ")":
                depth -= 1
                if depth == 0:
                    break
            if c.isspace() or c == "(" or c == ")":
                if tok:
                    args.append(tok)
                    tok = ""
                if c == "\n":
                    line += 1
            else:
                tok += c
            i += 1
        if tok:
            args.append(tok)
        i += 1
        rest = text[i:].split("\n", 1)[0]   # a comment after the ")" is on the link line too
        if "#" in rest:
            comments.append(rest[rest.index("#") + 1:])
            i += len(rest)
        pending_comments = []
        yield cmd, args, start_line, comments


def expand(arg, cmake_dir):
    arg = arg.replace("${CMAKE_CURRENT_SOURCE_DIR}", cmake_dir)
    arg = arg.replace("${PROJECT_SOURCE_DIR}", ROOT).replace("${CMAKE_SOURCE_DIR}", ROOT)
    if "${" in arg or "$<" in arg:
        return None
    return os.path.normpath(arg if os.path.isabs(arg) else os.path.join(cmake_dir, arg))


def read_targets():
    targets, aliases = {}, {}
    for top in ("fitter", "tools"):
        for d, subdirs, files in os.walk(os.path.join(ROOT, top)):
            subdirs[:] = sorted(s for s in subdirs if s not in ("python", "__pycache__"))
            if "CMakeLists.txt" not in files:
                continue
            path = os.path.join(d, "CMakeLists.txt")
            for cmd, args, line, comments in cmake_commands(path):
                if cmd in ("add_library", "add_executable") and args:
                    if len(args) >= 3 and args[1] == "ALIAS":
                        aliases[args[0]] = args[2]
                        continue
                    t = Target(args[0], "library" if cmd == "add_library" else "executable",
                               path, line)
                    for a in args[1:]:
                        if a in ("STATIC", "SHARED", "OBJECT", "INTERFACE", "MODULE",
                                 "EXCLUDE_FROM_ALL", "WIN32"):
                            if a == "INTERFACE":
                                t.kind = "interface"
                            continue
                        p = expand(a, d)
                        if p:
                            t.sources.append(p)
                    targets[t.name] = t
                elif cmd == "target_sources" and args and args[0] in targets:
                    for a in args[1:]:
                        if a in VISIBILITY:
                            continue
                        p = expand(a, d)
                        if p:
                            targets[args[0]].sources.append(p)
                elif cmd == "target_include_directories" and args[0] in targets:
                    for a in args[1:]:
                        if a in VISIBILITY or a in ("SYSTEM", "BEFORE", "AFTER"):
                            continue
                        p = expand(a, d)
                        if p:
                            targets[args[0]].include_dirs.append(p)
                elif cmd == "target_link_libraries" and args[0] in targets:
                    vis = "PUBLIC"   # the plain signature propagates like PUBLIC
                    for a in args[1:]:
                        if a in VISIBILITY:
                            vis = a
                            continue
                        targets[args[0]].links.append((a, vis, path, line, " ".join(comments)))
    runtime = Target(RUNTIME, "library", os.path.join(ROOT, "runtime", "CMakeLists.txt"), 0)
    runtime.include_dirs.append(os.path.join(ROOT, "include"))
    targets[RUNTIME] = runtime
    return targets, aliases


def assign_headers(targets):
    """Each header belongs to the target that compiles its .cpp (a library first), else to
    the one library of its folder; a header whose .cpp only executables compile is each one's
own. Returns header path -> owner name."""
    owner = {}
    for d in sorted({os.path.dirname(s) for t in targets.values() for s in t.sources}
                    | {t.dir for t in targets.values()}):
        if not os.path.isdir(d):
            continue
        libs_here = [t for t in targets.values() if t.dir == d and t.kind != "executable"]
        for f in sorted(os.listdir(d)):
            if not f.endswith(HEADER_EXT):
                continue
            h = os.path.join(d, f)
            stem = os.path.splitext(h)[0]
            compilers = [t for t in targets.values()
                         if any(os.path.splitext(s)[0] == stem for s in t.sources)]
            libs = [t for t in compilers if t.kind != "executable"]
            if libs:
                owner[h] = libs[0].name
            elif compilers:   # a source shared by executables is each one's own
                for t in compilers:
                    t.headers.append(h)
            elif len(libs_here) == 1:
                owner[h] = libs_here[0].name
    include_carm = os.path.join(ROOT, "include", "carm")
    for f in os.listdir(include_carm):
        owner[os.path.join(include_carm, f)] = RUNTIME
    for h, o in owner.items():
        targets[o].headers.append(h)
    return owner


def resolve(inc, including_file, roots):
    """The file a quoted include names: the includer's folder first, then the include roots."""
    cand = os.path.normpath(os.path.join(os.path.dirname(including_file), inc))
    if os.path.isfile(cand):
        return cand
    for r in roots:
        cand = os.path.normpath(os.path.join(r, inc))
        if os.path.isfile(cand):
            return cand
    return None


def public_closure(name, targets, aliases, seen=None):
    """The targets whose usage requirements reach a user of `name`: itself and its PUBLIC /
    INTERFACE dependencies, transitively."""
    seen = set() if seen is None else seen
    name = aliases.get(name, name)
    if name in seen or name not in targets:
        return seen
    seen.add(name)
    for dep, vis, *_ in targets[name].links:
        if vis != "PRIVATE":
            public_closure(dep, targets, aliases, seen)
    return seen


def main():
    global ROOT
    if len(sys.argv) > 2:
        print("usage: layering_test.py [repo_root]", file=sys.stderr)
        return 2
    ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) == 2 else
                           os.path.join(os.path.dirname(__file__), "..", ".."))
    if not os.path.isfile(os.path.join(ROOT, "fitter", "CMakeLists.txt")):
        print(f"layering_test: {ROOT} is not a carm checkout (no fitter/CMakeLists.txt); "
              "pass the repository root", file=sys.stderr)
        return 2
    targets, aliases = read_targets()
    owner = assign_headers(targets)
    roots = sorted({d for t in targets.values() for d in t.include_dirs})
    project = set(targets) | set(aliases)
    violations = []   # (kind, file, line, target, detail)

    included_by_others = {}   # header -> names of the other targets that include it
    uses = {}                 # target -> {owner: (file, line) of first include}
    for t in targets.values():
        uses[t.name] = {}
        if t.name == RUNTIME:   # its own build checks it; it includes nothing of the fitter
            continue
        for f in sorted(set(t.sources) | set(t.headers)):
            for lineno, inc, h, o in other_modules_includes(f, t.name, roots, owner):
                uses[t.name].setdefault(o, (f, lineno, inc))
                included_by_others.setdefault(h, []).append(t.name)
                record_include(t, f, lineno, inc, o, targets, aliases, violations)

    # Public headers: an include in a header that another target includes needs PUBLIC.
    for t in targets.values():
        public_deps = set()
        for dep, vis, *_ in t.links:
            if vis != "PRIVATE":
                public_deps |= public_closure(dep, targets, aliases)
        for h in t.headers:
            if (h not in included_by_others or t.name == RUNTIME
                    or t.kind == "executable"):
                continue
            for lineno, inc, _, o in other_modules_includes(h, t.name, roots, owner):
                if o in public_deps:
                    continue
                if (t.name, o) in KNOWN_EXCEPTIONS or any(
                        v[1] == h and v[2] == lineno for v in violations):
                    continue
                users = ", ".join(sorted(set(included_by_others[h])))
                violations.append(("unlinked", h, lineno, t.name,
                                   f'public header includes "{inc}" ({o}) but '
                                   f"{t.name} links {o} PRIVATE or not at all (its users: "
                                   f"{users}); link it PUBLIC"))

    # The page that states the layering must say what the sources do.
    module_uses = {}
    for t in targets.values():
        if t.module() in LAYERS:
            module_uses[t.module()] = {targets[o].module() for o in uses[t.name]
                                       if targets[o].module() in LAYERS
                                       and (t.name, o) not in KNOWN_EXCEPTIONS}
    for problem in check_docs_table(module_uses):
        violations.append(("docs", os.path.join(ROOT, "docs", "architecture.md"), 0, "-",
                           problem))

    # Dead links: a project library linked but never included.
    for t in targets.values():
        for dep, vis, cmake_file, line, comment in t.links:
            real = aliases.get(dep, dep)
            if dep not in project or real in uses[t.name]:
                continue
            if re.search(r"(^|[^A-Za-z0-9_:])" + re.escape(dep) + r"($|[^A-Za-z0-9_])",
                         comment):
                continue
            violations.append(("dead", cmake_file, line, t.name,
                               f"links {dep} ({vis}) but includes none of its headers; "
                               "drop it, or say why in a comment on the link line"))

    if not violations:
        n_inc = sum(len(u) for u in uses.values())
        print(f"layering: {len(targets)} targets, {n_inc} target-to-module uses, "
              "no violations")
        return 0
    violations.sort(key=lambda v: (v[0], v[1], v[2]))
    print(f"layering: {len(violations)} violation(s)")
    print(f"{'kind':<9} {'target':<22} {'where':<44} detail")
    for kind, f, line, tname, detail in violations:
        where = f"{os.path.relpath(f, ROOT)}:{line}" if line else os.path.relpath(f, ROOT)
        print(f"{kind:<9} {tname:<22} {where:<44} {detail}")
    return 1


def other_modules_includes(f, target_name, roots, owner):
    """Yields (line, include text, header path, owner) of each #include "..." in file f that
    names a header of another target."""
    if not os.path.isfile(f):
        return
    for lineno, text in enumerate(open(f, encoding="utf-8", errors="replace"), 1):
        m = INCLUDE_RE.match(text)
        if not m:
            continue
        h = resolve(m.group(1), f, roots)
        o = owner.get(h) if h else None
        if o is not None and o != target_name:
            yield lineno, m.group(1), h, o


def record_include(t, f, lineno, inc, o, targets, aliases, violations):
    if (t.name, o) in KNOWN_EXCEPTIONS:
        return
    reach = set()
    for dep, *_ in t.links:
        reach |= public_closure(dep, targets, aliases)
    if o not in reach:
        violations.append(("unlinked", f, lineno, t.name,
                           f'includes "{inc}" but does not link {o}, '
                           "directly or through a PUBLIC dependency"))
    lt, lo = layer_of(t), layer_of(targets[o])
    if lt is not None and lo is not None and lo > lt:
        violations.append(("layer", f, lineno, t.name,
                           f'layer {lt} includes "{inc}" of {o}, layer {lo}'))


def check_docs_table(module_uses):
    """The modules table of docs/architecture.md must give the layers LAYERS gives, and its
    "uses" column the fitter modules each module includes (known exceptions aside)."""
    path = os.path.join(ROOT, "docs", "architecture.md")
    if not os.path.isfile(path):
        return ["docs/architecture.md is missing"]
    found, declared = {}, {}
    for row in open(path, encoding="utf-8"):
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        if len(cells) == 4 and re.fullmatch(r"\d+", cells[0]):
            for mod in re.findall(r"`([a-z_]+)`", cells[1]):
                found[mod] = int(cells[0])
                uses_cell = re.sub(r"\([^)]*\)", "", cells[3])  # (notes) name no uses
                declared[mod] = set(re.findall(r"[a-z_]+", uses_cell)) & set(LAYERS)
    if found != LAYERS:
        diff = sorted(set(found.items()) ^ set(LAYERS.items()))
        return [f"the modules table and LAYERS disagree: {diff}"]
    problems = []
    for mod in sorted(LAYERS):
        actual = module_uses.get(mod, set())
        if declared[mod] != actual:
            problems.append(f"the row of `{mod}` says it uses {sorted(declared[mod])}, its "
                            f"sources include {sorted(actual)}")
    return problems


if __name__ == "__main__":
    sys.exit(main())
