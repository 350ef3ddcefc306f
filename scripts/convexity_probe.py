#!/usr/bin/env python3
"""2D convexity with two choices of convex polygon, for docs/VALIDATION.md,
"2D convexity: the gap to the paper" (standard library only).

Usage: python3 scripts/convexity_probe.py FILE [FILE ...]

FILE is an aggregate: the CSV that `soot` writes (header x,y,z,r, metres) or a
whitespace `r x y z` file in radius units (the authors' aggregates). For each of
the xy, xz and yz projections the script rasterises the union of the projected
discs on a grid of 0.1 mean radii and divides its area by the area of
  - the convex hull of the discs (what `soot analyze` computes exactly; the
    raster reproduces it to about 0.001 for equal radii, the case of the paper,
    for which the discs' hull is the centres' hull grown by r), and
  - the convex hull of the disc centres only (the alternative reading of the
    paper's "convex polygon"; it can exceed 1 for compact aggregates).
It prints the mean over the three projections of each ratio, then the mean and
sample standard deviation over the files.
"""
import math
import statistics
import sys
from collections import defaultdict

STEP = 0.1  # raster step, in mean radii


def load(path):
    """Centres and radii in units of the mean radius."""
    rows = []
    with open(path) as f:
        text = f.read().lstrip("\ufeff")
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#") or line[0].isalpha():
            continue
        cells = [float(c) for c in line.replace(",", " ").split()]
        rows.append(cells)
    if path.endswith(".csv"):
        pts = [(x, y, z, r) for x, y, z, r in rows]
    else:
        pts = [(x, y, z, r) for r, x, y, z in rows]
    mean_r = sum(p[3] for p in pts) / len(pts)
    return [tuple(v / mean_r for v in p) for p in pts]


def hull(points):
    """Convex hull (monotone chain), counter-clockwise."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def polygon_area_perimeter(poly):
    n = len(poly)
    if n < 3:
        per = 2 * math.dist(poly[0], poly[-1]) if n == 2 else 0.0
        return 0.0, per
    area = 0.0
    per = 0.0
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        area += x0 * y1 - x1 * y0
        per += math.dist(poly[i], poly[(i + 1) % n])
    return abs(area) / 2, per


def union_area(discs):
    """Area of the union of discs (x, y, r) by rasterisation."""
    r_max = max(d[2] for d in discs)
    cell = 2 * r_max
    x0 = min(d[0] - d[2] for d in discs)
    y0 = min(d[1] - d[2] for d in discs)
    x1 = max(d[0] + d[2] for d in discs)
    y1 = max(d[1] + d[2] for d in discs)
    buckets = defaultdict(list)
    for d in discs:
        buckets[(int((d[0] - x0) // cell), int((d[1] - y0) // cell))].append(d)
    nx, ny = int((x1 - x0) / STEP) + 1, int((y1 - y0) / STEP) + 1
    inside = 0
    for i in range(nx):
        x = x0 + (i + 0.5) * STEP
        gx = int((x - x0) // cell)
        for j in range(ny):
            y = y0 + (j + 0.5) * STEP
            gy = int((y - y0) // cell)
            if any(
                (x - cx) ** 2 + (y - cy) ** 2 < r * r
                for dx in (-1, 0, 1)
                for dy in (-1, 0, 1)
                for cx, cy, r in buckets.get((gx + dx, gy + dy), ())
            ):
                inside += 1
    return inside * STEP * STEP


def ratios(pts):
    """Mean over xy, xz, yz of (union / discs' hull, union / centres' hull)."""
    by_discs, by_centres = [], []
    for a, b in ((0, 1), (0, 2), (1, 2)):
        discs = [(p[a], p[b], p[3]) for p in pts]
        union = union_area(discs)
        poly = hull([(d[0], d[1]) for d in discs])
        area, per = polygon_area_perimeter(poly)
        # Equal radii: the discs' hull is the centres' hull grown by r.
        r = statistics.fmean(d[2] for d in discs)
        by_discs.append(union / (area + per * r + math.pi * r * r))
        by_centres.append(union / area if area > 0 else float("nan"))
    return statistics.fmean(by_discs), statistics.fmean(by_centres)


def main(paths):
    if not paths:
        sys.exit(__doc__)
    results = []
    for path in paths:
        d, c = ratios(load(path))
        results.append((d, c))
        print(f"{path}: discs' hull {d:.3f}, centres' hull {c:.3f}")
    if len(results) > 1:
        for k, name in enumerate(("discs' hull", "centres' hull")):
            v = [r[k] for r in results]
            print(f"mean over {len(v)}: {name} {statistics.fmean(v):.3f} sd {statistics.stdev(v):.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
