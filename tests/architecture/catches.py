"""The verdict on one case of a *_catches_test.py (a check run on a deliberately broken copy
of the tree): shared so that every such test judges and prints its cases alike."""


def verdict(name, rc, out, expect):
    """expect None: the check must pass (exit 0); else it must exit 1 with one output line
    holding every piece of `expect`. Prints the case's line, and the check's output when the
    case failed; returns whether it held."""
    if expect is None:
        ok = rc == 0
    else:
        ok = rc == 1 and any(all(e in line for e in expect) for line in out.splitlines())
    print(f"{'ok  ' if ok else 'FAIL'} {name}: exit {rc}")
    if not ok:
        print(out)
    return ok
