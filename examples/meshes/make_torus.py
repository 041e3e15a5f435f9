#!/usr/bin/env python3
"""Writes torus.obj: a torus for `btfkit render --geometry examples/meshes/torus.obj`.

Centred on the origin, z up, fitting the unit cube like the analytic shapes (render/geometry.hpp):
the tube's centre circle has radius R = 0.35 in the plane z = 0, the tube radius r = 0.15. A point
at angle phi around z (from +x towards +y) and theta around the tube (0 at the outer equator,
towards +z) is ((R + r cos theta) cos phi, (R + r cos theta) sin phi, r sin theta), its normal
(cos theta cos phi, cos theta sin phi, sin theta), pointing out.

Texture coordinates: u = U_TILES phi / 2 pi (the texture repeats twice around the ring),
v = theta / 2 pi (once around the tube): at the tube's centre line a tile is about 1.1 x 0.94
scene units. The seams (phi = 0, theta = 0) have their own texture coordinates (u = 2, v = 1),
positions and normals are shared. Tangent (+u) along phi, bitangent (+v) along theta: tangent x
bitangent = the outward normal, no mirrored triangles.

The faces are quads, corners counter-clockwise seen from outside; btfkit splits each into two
triangles (render/obj_mesh.hpp). Python 3 standard library only:

    python3 examples/meshes/make_torus.py [OUTPUT.obj]   (default: torus.obj next to this script)
"""
import math
import os
import sys

R, r = 0.35, 0.15
N_PHI, N_THETA = 64, 24  # quads around the ring and around the tube: 1536 quads, 3072 triangles
U_TILES = 2


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "torus.obj")
    lines = [
        "# A torus, R = %g, r = %g, %d x %d quads, u in [0, %d] around z, v in [0, 1] around the tube." % (R, r, N_PHI, N_THETA, U_TILES),
        "# Written by examples/meshes/make_torus.py (its docstring says how it is laid out).",
        "o torus",
    ]
    def idx(i, j):  # 1-based position / normal index of grid point (i around z, j around the tube)
        return (i % N_PHI) * N_THETA + (j % N_THETA) + 1
    def tidx(i, j):  # 1-based texture coordinate index: the seams have their own
        return i * (N_THETA + 1) + j + 1
    def num(x):
        s = "%.6f" % x
        return "0" if s in ("0.000000", "-0.000000") else s.rstrip("0").rstrip(".")
    for i in range(N_PHI):
        phi = 2 * math.pi * i / N_PHI
        for j in range(N_THETA):
            theta = 2 * math.pi * j / N_THETA
            ring = R + r * math.cos(theta)
            lines.append("v %s %s %s" % (num(ring * math.cos(phi)), num(ring * math.sin(phi)), num(r * math.sin(theta))))
    for i in range(N_PHI):
        phi = 2 * math.pi * i / N_PHI
        for j in range(N_THETA):
            theta = 2 * math.pi * j / N_THETA
            lines.append("vn %s %s %s" % (num(math.cos(theta) * math.cos(phi)), num(math.cos(theta) * math.sin(phi)), num(math.sin(theta))))
    for i in range(N_PHI + 1):
        for j in range(N_THETA + 1):
            lines.append("vt %s %s" % (num(U_TILES * i / N_PHI), num(j / N_THETA)))
    lines.append("s 1")
    for i in range(N_PHI):
        for j in range(N_THETA):
            corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
            lines.append("f " + " ".join("%d/%d/%d" % (idx(a, b), tidx(a, b), idx(a, b)) for a, b in corners))
    with open(out, "w", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
