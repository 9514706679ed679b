#!/usr/bin/env python3
"""Writes stalk_behind_leaf.pcd: a small labeled cloud in the camera optical frame (z forward,
x right, y down), the default input of `./unveil.sh demo` and of the tests.

A red stalk (label 1), a tube of radius 4 mm and 60 mm long, stands vertically 0.45 m ahead of the
camera; a green leaf (label 0), a flat disc of radius 40 mm, hangs 0.1 m in front of it and hides
the stalk's left part. Only what the camera can see is kept: stalk points whose ray crosses the
leaf are dropped, as a depth camera would never return them. Deterministic, no dependencies:
    python3 data/canned/make_canned.py > data/canned/stalk_behind_leaf.pcd
"""
import math
import struct

def pack_rgb(r, g, b):
    return struct.unpack("<f", struct.pack("<I", (r << 16) | (g << 8) | b))[0]

LEAF_Z, LEAF_C, LEAF_R = 0.35, (-0.035, 0.0), 0.04
def ray_hits_leaf(p):
    t = LEAF_Z / p[2]                 # the ray camera -> p crosses the leaf plane at t * p
    x, y = t * p[0] - LEAF_C[0], t * p[1] - LEAF_C[1]
    return x * x + y * y <= LEAF_R * LEAF_R

points = []
# stalk: tube axis along y at x = 0, z = 0.45; the camera sees its front half
for iy in range(31):                  # 2 mm steps over 60 mm
    y = -0.03 + 0.002 * iy
    for ia in range(7):               # front half of the tube, -90..90 deg
        a = math.radians(-90 + 30 * ia)
        p = (0.004 * math.sin(a), y, 0.45 - 0.004 * math.cos(a))
        if not ray_hits_leaf(p):
            points.append((p, pack_rgb(200, 30, 30), 1))
# leaf: a disc of 3 mm grid points in the plane z = 0.35
n = int(LEAF_R / 0.003)
for ix in range(-n, n + 1):
    for iy in range(-n, n + 1):
        x, y = 0.003 * ix, 0.003 * iy
        if x * x + y * y <= LEAF_R * LEAF_R:
            points.append(((LEAF_C[0] + x, LEAF_C[1] + y, LEAF_Z), pack_rgb(40, 140, 40), 0))
# two invalid depth pixels, as librealsense marks them: they must be ignored
points.append(((0.0, 0.0, 0.0), pack_rgb(0, 0, 0), 0))
points.append(((0.0, 0.0, 0.0), pack_rgb(0, 0, 0), 1))

print("# .PCD v0.7 - unveil canned cloud, see make_canned.py")
print("VERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 1")
print(f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\nDATA ascii")
for (x, y, z), rgb, label in points:
    print(f"{x:.7g} {y:.7g} {z:.7g} {rgb:.9g} {label}")
