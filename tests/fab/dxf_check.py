#!/usr/bin/python3
"""Reads a weft DXF back with ezdxf (an independent reader) and compares it with the SVG of the
same drawing (tests/fab/test_fab_dxf.cpp runs it).

usage: dxf_check.py FILE.dxf FILE.svg [--single-layer]

Checks: ezdxf.recover finds no errors and makes no fixes, doc.audit() is clean; AutoCAD R2000 or
later; $INSUNITS = 4 (mm), $MEASUREMENT = 1; only LWPOLYLINE entities (no TEXT, no splines);
layers CUT (ACI 1), SCORE (ACI 5), ENGRAVE (ACI 7) or everything on layer 0 (colour 7); every
piece outline of the SVG's cut layer equals a closed CUT polyline of the DXF vertex by vertex
within 1e-3 mm, every SVG circle of the cut layer a two-vertex bulge circle (centre and radius
within 1e-3 mm), and the DXF holds no other cut lines. Prints one summary line; exit status 0
when everything holds, 1 otherwise (with the reasons), 3 when ezdxf is missing.
"""
import re
import sys
import xml.etree.ElementTree as ET

try:
    import ezdxf
    from ezdxf import recover
except ImportError:
    print("ezdxf missing (Debian package python3-ezdxf)")
    sys.exit(3)

TOL = 1e-3
SVG = "{http://www.w3.org/2000/svg}"


def parse_path(d):
    pts = []
    for x, y in re.findall(r"[ML]\s*([-0-9.eE]+)[ ,]+([-0-9.eE]+)", d):
        pts.append((float(x), float(y)))
    return pts, d.strip().endswith("Z")


def main():
    dxf_file, svg_file = sys.argv[1], sys.argv[2]
    single = "--single-layer" in sys.argv[3:]
    problems = []
    doc, rec = recover.readfile(dxf_file)
    if rec.has_errors or rec.fixes:
        problems.append("recover: %d errors, %d fixes: %s" % (len(rec.errors), len(rec.fixes),
                        "; ".join(e.message for e in list(rec.errors) + list(rec.fixes))[:400]))
    aud = doc.audit()
    if aud.has_errors or aud.fixes:
        problems.append("audit: %d errors, %d fixes" % (len(aud.errors), len(aud.fixes)))
    if doc.dxfversion < "AC1015":
        problems.append("version %s is older than R2000" % doc.dxfversion)
    if doc.header.get("$INSUNITS") != 4:
        problems.append("$INSUNITS %s" % doc.header.get("$INSUNITS"))
    if doc.header.get("$MEASUREMENT") != 1:
        problems.append("$MEASUREMENT %s" % doc.header.get("$MEASUREMENT"))
    want_layers = {"0": 7} if single else {"CUT": 1, "SCORE": 5, "ENGRAVE": 7}
    for name, aci in want_layers.items():
        if name not in doc.layers:
            problems.append("layer %s missing" % name)
        elif doc.layers.get(name).dxf.color != aci:
            problems.append("layer %s colour %d, want %d" % (name, doc.layers.get(name).dxf.color, aci))

    outlines, circles, counts = [], [], {}
    for e in doc.modelspace():
        t = e.dxftype()
        counts[t] = counts.get(t, 0) + 1
        if t != "LWPOLYLINE":
            problems.append("entity %s" % t)
            continue
        layer = e.dxf.layer
        if layer not in want_layers:
            problems.append("entity on layer %s" % layer)
        if e.dxf.color != 256:
            problems.append("entity colour %d is not BYLAYER" % e.dxf.color)
        pts = list(e.get_points("xyb"))
        if single or layer != "CUT":
            continue
        if not e.closed:
            problems.append("open polyline on CUT")
        if len(pts) == 2 and abs(pts[0][2] - 1) < 1e-12 and abs(pts[1][2] - 1) < 1e-12:
            (x0, y0, _), (x1, y1, _) = pts
            circles.append(((x0 + x1) / 2, (y0 + y1) / 2, abs(x1 - x0) / 2))
        else:
            outlines.append([(x, y) for x, y, _ in pts])

    root = ET.parse(svg_file).getroot()
    height = float(root.get("viewBox").split()[3])
    cut = [g for g in root.iter(SVG + "g") if g.get("id") == "cut"]
    if len(cut) != 1:
        problems.append("SVG has %d cut layers" % len(cut))
    svg_outlines, svg_circles = [], []
    for g in cut:
        for el in g.iter():
            if el.tag == SVG + "path":
                pts, closed = parse_path(el.get("d"))
                svg_outlines.append([(x, height - y) for x, y in pts])
            elif el.tag == SVG + "circle":
                svg_circles.append((float(el.get("cx")), height - float(el.get("cy")), float(el.get("r"))))

    if not single:
        worst = 0.0
        if len(outlines) != len(svg_outlines):
            problems.append("%d DXF outlines, %d SVG outlines" % (len(outlines), len(svg_outlines)))
        left = list(outlines)
        for so in svg_outlines:
            best, bi = None, -1
            for i, do in enumerate(left):
                if len(do) != len(so):
                    continue
                dev = max(max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(so, do))
                if best is None or dev < best:
                    best, bi = dev, i
            if best is None or best > TOL:
                problems.append("SVG outline with %d vertices has no DXF match (best %s mm)" % (len(so), best))
            else:
                worst = max(worst, best)
                left.pop(bi)
        if len(circles) != len(svg_circles):
            problems.append("%d DXF circles, %d SVG circles" % (len(circles), len(svg_circles)))
        key = lambda c: (round(c[0], 2), round(c[1], 2))
        for a, b in zip(sorted(circles, key=key), sorted(svg_circles, key=key)):
            dev = max(abs(a[i] - b[i]) for i in range(3))
            if dev > TOL:
                problems.append("circle at %.3f,%.3f differs by %g mm" % (a[0], a[1], dev))
                break
            worst = max(worst, dev)
    print("%s: %s, %d outlines, %d holes, entities %s, worst deviation %.2g mm, recover fixes %d, audit errors %d, %s"
          % (dxf_file, doc.dxfversion, len(outlines), len(circles), counts, worst if not single else 0.0,
             len(rec.fixes), len(aud.errors), "ok" if not problems else "PROBLEMS"))
    for p in problems[:20]:
        print("  " + p)
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
