"""Checks that each SVG report parses as XML and is self-contained (no script, no external
reference, a viewBox on the root). Usage: check_svg.py FILE.svg..."""
import sys
import xml.dom.minidom


def check(path):
    with open(path, "rb") as f:
        data = f.read()
    doc = xml.dom.minidom.parseString(data)  # raises on malformed XML
    root = doc.documentElement
    problems = []
    if root.tagName != "svg":
        problems.append("root element is <%s>, not <svg>" % root.tagName)
    if not root.getAttribute("viewBox"):
        problems.append("no viewBox on the root")
    for tag in ("script", "image", "foreignObject", "use", "style"):
        if doc.getElementsByTagName(tag):
            problems.append("contains <%s>" % tag)
    for el in doc.getElementsByTagName("*"):
        for name in el.attributes.keys():
            if name.endswith("href") or name.startswith("on"):
                problems.append("attribute %s on <%s>" % (name, el.tagName))
    text = data.decode("utf-8")
    if "@font-face" in text or "url(" in text:
        problems.append("external font or url() reference")
    return problems


def main():
    bad = 0
    for path in sys.argv[1:]:
        try:
            problems = check(path)
        except Exception as e:  # a parse error names the line and column
            problems = ["not well-formed XML: %s" % e]
        for p in problems:
            print("%s: %s" % (path, p))
        bad += bool(problems)
        if not problems:
            print("%s: ok" % path)
    return 1 if bad or len(sys.argv) < 2 else 0


if __name__ == "__main__":
    sys.exit(main())
