#!/usr/bin/env python3
"""Writes the tiny example scene in this folder (docs/SCENES.md): a 24 m x 24 m site with a road,
a kerbed sidewalk, a lawn, a U-shaped building around a courtyard, one tree and one parked car.
Run from anywhere: python3 scenes/courtyard/make_courtyard.py (the output is committed)."""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
KERB = 0.12
KD = {
    "road_asphalt": (0.18, 0.18, 0.19), "sidewalk_paving": (0.55, 0.53, 0.50),
    "sidewalk_kerb": (0.72, 0.72, 0.70), "grass_lawn": (0.22, 0.45, 0.15),
    "building_plaster": (0.82, 0.77, 0.64), "building_roof_tile": (0.55, 0.25, 0.18),
    "tree_trunk_bark": (0.30, 0.22, 0.14), "tree_canopy_oak": (0.16, 0.34, 0.10),
    "vehicle_paint_red": (0.60, 0.06, 0.05), "vehicle_glass": (0.08, 0.10, 0.12),
}


class Mesh:
    def __init__(self):
        self.v, self.f, self.mats = [], [], []

    def vert(self, p):
        self.v.append(p)
        return len(self.v)  # OBJ indices are 1-based

    def tri(self, a, b, c, mat):
        if mat not in self.mats:
            self.mats.append(mat)
        self.f.append((a, b, c, mat))

    def quad(self, ps, mat):  # counter-clockwise seen from outside
        i = [self.vert(p) for p in ps]
        self.tri(i[0], i[1], i[2], mat)
        self.tri(i[0], i[2], i[3], mat)

    def wall(self, a, b, z0, z1, mat):  # outside to the right of a -> b
        self.quad([(a[0], a[1], z0), (b[0], b[1], z0), (b[0], b[1], z1), (a[0], a[1], z1)], mat)

    def up(self, x0, y0, x1, y1, z, mat):
        self.quad([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], mat)

    def box(self, lo, hi, mat):
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        for a, b in [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]:
            self.wall(a, b, z0, z1, mat)
        self.up(x0, y0, x1, y1, z1, mat)
        self.quad([(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)], mat)

    def save(self, path):
        stem = os.path.splitext(os.path.basename(path))[0]
        fmt = lambda x: "%.4f" % (0.0 if abs(x) < 5e-5 else x)
        with open(path, "w") as out:
            out.write("# ugvreg mesh: %d vertices, %d triangles\nmtllib %s.mtl\n" % (len(self.v), len(self.f), stem))
            for p in self.v:
                out.write("v %s %s %s\n" % tuple(fmt(c) for c in p))
            current = None
            for a, b, c, mat in self.f:
                if mat != current:
                    out.write("usemtl %s\n" % mat)
                    current = mat
                out.write("f %d %d %d\n" % (a, b, c))
        with open(os.path.splitext(path)[0] + ".mtl", "w") as out:
            out.write("# ugvreg materials: name prefix = semantic class, Kd = albedo (docs/SCENES.md)\n")
            for mat in self.mats:
                out.write("newmtl %s\nKd %s\n" % (mat, " ".join(fmt(c) for c in KD[mat])))


def ground(m):
    xs = [0, 4, 8, 12, 16, 20, 24]
    ys = [(0, 3.5, "road_asphalt"), (3.5, 7, "road_asphalt"), (7, 9, "sidewalk_paving"),
          (9, 12, "grass_lawn"), (12, 17, "sidewalk_paving"), (17, 24, "grass_lawn")]
    for y0, y1, mat in ys:
        z = 0.0 if mat.startswith("road") else KERB
        for x0, x1 in zip(xs, xs[1:]):
            m.up(x0, y0, x1, y1, z, mat)
    for x0, x1 in zip(xs, xs[1:]):  # kerb face at y = 7, facing the road (-y)
        m.wall((x0, 7), (x1, 7), 0.0, KERB, "sidewalk_kerb")


def building(m):
    # A U around a courtyard open to the south: outline counter-clockwise, so outside is right.
    outline = [(4, 12), (9, 12), (9, 17), (15, 17), (15, 12), (20, 12), (20, 22), (4, 22)]
    for a, b in zip(outline, outline[1:] + outline[:1]):
        m.wall(a, b, KERB, 9.0, "building_plaster")
    for x0, y0, x1, y1 in [(4, 12, 9, 22), (9, 17, 15, 22), (15, 12, 20, 22)]:
        m.up(x0, y0, x1, y1, 9.0, "building_roof_tile")


def tree(m, cx, cy):
    sides, r, h = 8, 0.2, 3.6
    for k in range(sides):
        t0, t1 = 2 * math.pi * k / sides, 2 * math.pi * (k + 1) / sides
        a = (cx + r * math.cos(t0), cy + r * math.sin(t0))
        b = (cx + r * math.cos(t1), cy + r * math.sin(t1))
        m.wall(a, b, KERB, KERB + h, "tree_trunk_bark")  # counter-clockwise: outside is right
    seg, rings, rad, half_h = 12, 8, 2.2, 1.8
    cz = KERB + 3.0 + half_h
    point = lambda pol, az: m.vert((cx + rad * math.sin(pol) * math.cos(az),
                                    cy + rad * math.sin(pol) * math.sin(az), cz + half_h * math.cos(pol)))
    top = point(0, 0)
    ring = [[point(math.pi * r_ / rings, 2 * math.pi * k / seg) for k in range(seg)] for r_ in range(1, rings)]
    bottom = point(math.pi, 0)
    for k in range(seg):
        k1 = (k + 1) % seg
        m.tri(top, ring[0][k], ring[0][k1], "tree_canopy_oak")
        for r_ in range(rings - 2):
            m.tri(ring[r_][k], ring[r_ + 1][k], ring[r_ + 1][k1], "tree_canopy_oak")
            m.tri(ring[r_][k], ring[r_ + 1][k1], ring[r_][k1], "tree_canopy_oak")
        m.tri(bottom, ring[-1][k1], ring[-1][k], "tree_canopy_oak")


def car():
    m = Mesh()  # object frame: x forward, y left, z up, origin on the ground under its centre
    m.box((-2.2, -0.9, 0.25), (2.2, 0.9, 0.95), "vehicle_paint_red")
    m.box((-1.2, -0.82, 0.95), (0.9, 0.82, 1.45), "vehicle_glass")
    return m


def main():
    static = Mesh()
    ground(static)
    building(static)
    tree(static, 12.0, 14.5)
    static.save(os.path.join(HERE, "static.obj"))
    os.makedirs(os.path.join(HERE, "objects"), exist_ok=True)
    car().save(os.path.join(HERE, "objects", "car_red.obj"))


if __name__ == "__main__":
    main()
