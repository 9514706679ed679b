#!/usr/bin/python3
"""Writes vine.bag, the ROS 1 twin of vine.mcap, with Debian's python3-rosbag.

The same messages as make_mcap.mjs, in ROS 1 serialization: three 5x-undersampled vine frames as
sensor_msgs/PointCloud2 the way the RealSense wrapper publishes them (rgb a FLOAT32 holding the
packed bytes, padded 32-byte points, fields out of order), one labeled FLOAT64 cloud (two rows) on
a second topic, and the camera poses on /tf and /tf_static. Chunks are lz4-compressed, one cloud a
chunk or so. The message types' md5sums and definitions are read from the ROS message headers
Debian installs (libsensor-msgs-dev, libtf2-msgs-dev), so that the connection records are exactly
what a ROS 1 recorder writes.

Usage: /usr/bin/python3 make_bag.py OUT.bag FRAME1.pcd FRAME2.pcd ... (binary PCDs of
`unveil undersample --every 5 --format binary`); regenerate.sh runs it.
"""
import ast
import math
import os
import re
import struct
import sys

import genpy
import rosbag


def read_binary_pcd(path):
    buf = open(path, "rb").read()
    marker = buf.index(b"DATA binary\n")
    header = buf[:marker].decode("latin1").split("\n")
    get = lambda key: next(l for l in header if l.startswith(key + " ")).split(" ")[1:]
    fields, sizes, counts = get("FIELDS"), [int(s) for s in get("SIZE")], [int(c) for c in get("COUNT")]
    offsets, step = {}, 0
    for f, s, c in zip(fields, sizes, counts):
        offsets[f] = step
        step += s * c
    n = int(get("POINTS")[0])
    start = marker + len(b"DATA binary\n")
    offsets.setdefault("rgb", offsets.get("rgba"))
    return {"n": n, "step": step, "offsets": offsets, "data": buf[start:start + n * step]}


def message_traits(header):
    """(type, md5sum, definition) of a message, from its C++ header's message_traits."""
    text = open(header).read()

    def value(trait):
        m = re.search(r"struct " + trait + r"<[^{]*\{\s*static const char\* value\(\)\s*\{\s*return ((?:\s*\"(?:[^\"\\]|\\.)*\")+)\s*;",
                      text)
        if not m:
            sys.exit("make_bag.py: no %s in %s" % (trait, header))
        return "".join(ast.literal_eval(s) for s in re.findall(r"\"(?:[^\"\\]|\\.)*\"", m.group(1)))

    return value("DataType"), value("MD5Sum"), value("Definition")


class RawType:
    """What rosbag's raw write wants of a message class: its md5sum and full definition."""

    def __init__(self, traits):
        self._type, self._md5sum, self._full_text = traits


def ros_string(s):
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def header(sec, nsec, frame):
    return struct.pack("<III", 0, sec, nsec) + ros_string(frame)


def tf_message(transforms):
    out = struct.pack("<I", len(transforms))
    for t in transforms:
        out += header(t["sec"], t["nsec"], t["parent"]) + ros_string(t["child"])
        out += struct.pack("<7d", *t["p"], *t["q"])
    return out


def point_cloud2(sec, nsec, frame, height, width, fields, step, data):
    out = header(sec, nsec, frame) + struct.pack("<II", height, width) + struct.pack("<I", len(fields))
    for name, offset, datatype in fields:
        out += ros_string(name) + struct.pack("<IBI", offset, datatype, 1)
    out += struct.pack("<BII", 0, step, step * width) + struct.pack("<I", len(data)) + data + struct.pack("<B", 0)
    return out


def realsense_cloud(pcd):
    """x y z at 0 4 8, rgb at 16, 32 bytes a point."""
    out = bytearray(pcd["n"] * 32)
    o, s, d = pcd["offsets"], pcd["step"], pcd["data"]
    for i in range(pcd["n"]):
        out[i * 32:i * 32 + 12] = d[i * s + o["x"]:i * s + o["x"] + 12]
        out[i * 32 + 16:i * 32 + 20] = d[i * s + o["rgb"]:i * s + o["rgb"] + 4]
    return bytes(out)


def labeled_cloud(pcd):
    """FLOAT64 x y z at 0 8 16, label UINT32 at 24, rgba UINT32 at 28; an even number of points."""
    n = pcd["n"] - pcd["n"] % 2
    out = bytearray(n * 32)
    o, s, d = pcd["offsets"], pcd["step"], pcd["data"]
    for i in range(n):
        b = i * s
        xyz = struct.unpack_from("<3f", d, b + o["x"])
        struct.pack_into("<3d", out, i * 32, *xyz)
        out[i * 32 + 24:i * 32 + 28] = d[b + o["label"]:b + o["label"] + 4]
        out[i * 32 + 28:i * 32 + 32] = d[b + o["rgb"]:b + o["rgb"] + 4]
    return bytes(out)


def camera_pose(s):
    """base_link -> camera_link at time index s: the arc of make_mcap.mjs."""
    a = 0.05 * s
    return {"p": [0.4 + 0.01 * s, -0.02 * s, 0.3], "q": [0, math.sin(a / 2), 0, math.cos(a / 2)]}


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: make_bag.py OUT.bag FRAME1.pcd FRAME2.pcd ...")
    out, frames = sys.argv[1], sys.argv[2:]
    pc2 = RawType(message_traits("/usr/include/sensor_msgs/PointCloud2.h"))
    tfm = RawType(message_traits("/usr/include/tf2_msgs/TFMessage.h"))
    t0 = 1700000000
    tmp = out + ".tmp"
    bag = rosbag.Bag(tmp, "w", compression="lz4", chunk_threshold=64 * 1024)

    def add(topic, raw_type, sec, nsec, data):
        msg = (raw_type._type, data, raw_type._md5sum, raw_type)
        bag.write(topic, msg, genpy.Time(sec, nsec), raw=True)

    add("/tf_static", tfm, t0, 0, tf_message([
        {"sec": t0, "nsec": 0, "parent": "world", "child": "base_link", "p": [0.1, 0.2, 0.8],
         "q": [0, 0, math.sin(0.15), math.cos(0.15)]},
        {"sec": t0, "nsec": 0, "parent": "camera_link", "child": "camera_color_optical_frame", "p": [0, 0.015, 0],
         "q": [-0.5, 0.5, -0.5, 0.5]}]))
    for k, path in enumerate(frames):
        pcd = read_binary_pcd(path)
        sec, nsec = t0, 100000000 + 200000000 * k
        for s, dn in ((2 * k, -50000000), (2 * k + 1, 50000000)):
            add("/tf", tfm, sec, nsec + dn,
                tf_message([dict(sec=sec, nsec=nsec + dn, parent="base_link", child="camera_link", **camera_pose(s))]))
        rs = [("rgb", 16, 7), ("x", 0, 7), ("z", 8, 7), ("y", 4, 7)]
        add("/camera/depth/color/points", pc2, sec, nsec + 1000,
            point_cloud2(sec, nsec, "camera_color_optical_frame", 1, pcd["n"], rs, 32, realsense_cloud(pcd)))
        if k == 0:
            lf = [("x", 0, 8), ("y", 8, 8), ("z", 16, 8), ("label", 24, 6), ("rgba", 28, 6)]
            add("/camera/labeled", pc2, sec, nsec + 2000,
                point_cloud2(sec, nsec, "camera_color_optical_frame", 2, pcd["n"] // 2, lf, 32, labeled_cloud(pcd)))
    bag.close()
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
