#!/usr/bin/env python3
"""Generate graspsynth's project-made test objects (ASCII STL, metres).

Run from anywhere: `python3 objects/generate.py` rewrites, next to this
script:

- box.stl       0.05 x 0.06 x 0.08 m box centred on its origin;
- cylinder.stl  radius 0.03 m, height 0.10 m, axis z, centred (32 sides);
- sphere.stl    radius 0.035 m, centred (UV sphere, 12 x 24);
- mug.stl       a mug-like, non-convex object made of 25 convex pieces
                (written as separate closed shells, like a V-HACD file):
                16 wall segments (outer radius 0.04 m, wall 0.006 m,
                height 0.09 m), a 16-sided bottom 0.008 m thick and a
                C-shaped handle of 8 boxes on the +x side. Origin at the
                centre of the bottom face, axis z.

Every shell is closed and outward oriented; the output is deterministic.
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def write_stl(path, name, tris):
    with open(path, "w") as f:
        f.write(f"solid {name}\n")
        for a, b, c in tris:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            ln = math.sqrt(sum(x * x for x in n)) or 1.0
            f.write("  facet normal %.9g %.9g %.9g\n    outer loop\n" % tuple(x / ln for x in n))
            for p in (a, b, c):
                f.write("      vertex %.9g %.9g %.9g\n" % tuple(p))
            f.write("    endloop\n  endfacet\n")
        f.write(f"endsolid {name}\n")


def hull_prism(bottom, top):
    """Closed prism between two congruent convex polygons (CCW seen from +z)."""
    n = len(bottom)
    tris = []
    for i in range(1, n - 1):
        tris.append((bottom[0], bottom[i + 1], bottom[i]))  # facing -z
        tris.append((top[0], top[i], top[i + 1]))  # facing +z
    for i in range(n):
        j = (i + 1) % n
        tris.append((bottom[i], bottom[j], top[j]))
        tris.append((bottom[i], top[j], top[i]))
    return tris


def box(cx, cy, cz, sx, sy, sz):
    hx, hy, hz = sx / 2, sy / 2, sz / 2
    sq = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    b = [(cx + x, cy + y, cz - hz) for x, y in sq]
    t = [(cx + x, cy + y, cz + hz) for x, y in sq]
    return hull_prism(b, t)


def cylinder(r, h, n, z0=None):
    z0 = -h / 2 if z0 is None else z0
    ring = [(r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n)) for k in range(n)]
    return hull_prism([(x, y, z0) for x, y in ring], [(x, y, z0 + h) for x, y in ring])


def sphere(r, n_lat, n_lon):
    def p(i, j):
        th = math.pi * i / n_lat
        ph = 2 * math.pi * j / n_lon
        return (r * math.sin(th) * math.cos(ph), r * math.sin(th) * math.sin(ph), r * math.cos(th))

    tris = []
    for i in range(n_lat):
        for j in range(n_lon):
            a, b, c, d = p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)
            if i > 0:
                tris.append((a, b, d))
            if i < n_lat - 1:
                tris.append((b, c, d))
    return tris


def mug():
    r_out, wall, h, floor, n = 0.04, 0.006, 0.09, 0.008, 16
    r_in = r_out - wall
    tris = []
    for k in range(n):
        a0, a1 = 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n
        quad = [
            (r_in * math.cos(a0), r_in * math.sin(a0)),
            (r_out * math.cos(a0), r_out * math.sin(a0)),
            (r_out * math.cos(a1), r_out * math.sin(a1)),
            (r_in * math.cos(a1), r_in * math.sin(a1)),
        ]
        tris += hull_prism([(x, y, floor) for x, y in quad], [(x, y, h) for x, y in quad])
    outer = [(r_out * math.cos(2 * math.pi * k / n), r_out * math.sin(2 * math.pi * k / n)) for k in range(n)]
    tris += hull_prism([(x, y, 0.0) for x, y in outer], [(x, y, floor) for x, y in outer])
    # Handle: a C of boxes, 0.012 thick (y), 0.01 x 0.01 section, on +x.
    x0 = r_out * math.cos(math.pi / n) - 0.002  # sink slightly into the wall chord
    t = 0.01
    tris += box(x0 + 0.012, 0.0, 0.075, 0.024, 0.012, t)  # upper arm
    tris += box(x0 + 0.012, 0.0, 0.025, 0.024, 0.012, t)  # lower arm
    for k in range(6):  # upright, 6 stacked blocks
        z = 0.03 + 0.04 * (k + 0.5) / 6
        tris += box(x0 + 0.024 + t / 2, 0.0, z, t, 0.012, 0.04 / 6)
    return tris


def main():
    write_stl(os.path.join(HERE, "box.stl"), "box", box(0, 0, 0, 0.05, 0.06, 0.08))
    write_stl(os.path.join(HERE, "cylinder.stl"), "cylinder", cylinder(0.03, 0.10, 32))
    write_stl(os.path.join(HERE, "sphere.stl"), "sphere", sphere(0.035, 12, 24))
    write_stl(os.path.join(HERE, "mug.stl"), "mug", mug())


if __name__ == "__main__":
    main()
