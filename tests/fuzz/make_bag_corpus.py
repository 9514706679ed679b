#!/usr/bin/python3
"""Writes the seed corpus of fuzz_rosbag1 into tests/fuzz/corpus/fuzz_rosbag1/ (deterministic; the
files are committed, this script only says where each came from). Needs Debian's python3-rosbag,
hence /usr/bin/python3 (make_corpus.py writes the other targets' seeds).

Small ROS 1 bags of data/recordings/make_bag.py's messages (a 3-point PointCloud2, a TFMessage)
in every chunk compression (none, lz4, bz2) with one or several chunks, the same bags cut short
(inside a chunk, before the index) and without their index, the bag a killed recorder leaves (index
position 0, the last chunk's sizes still 0), and a bag that is only its header.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "data", "recordings"))
import make_bag  # noqa: E402
import genpy  # noqa: E402
import rosbag  # noqa: E402

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "fuzz_rosbag1")


def small_bag(path, compression, threshold):
    pc2 = make_bag.RawType(make_bag.message_traits("/usr/include/sensor_msgs/PointCloud2.h"))
    tfm = make_bag.RawType(make_bag.message_traits("/usr/include/tf2_msgs/TFMessage.h"))
    bag = rosbag.Bag(path, "w", compression=compression, chunk_threshold=threshold)
    tf = make_bag.tf_message([{"sec": 5, "nsec": 7, "parent": "world", "child": "cam", "p": [1, 2, 3], "q": [0, 0, 0, 1]}])
    bag.write("/tf", (tfm._type, tf, tfm._md5sum, tfm), genpy.Time(5, 7), raw=True)
    pts = bytes(range(48))
    cloud = make_bag.point_cloud2(5, 9, "cam", 1, 3, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgb", 12, 7)], 16, pts)
    bag.write("/points", (pc2._type, cloud, pc2._md5sum, pc2), genpy.Time(5, 9), raw=True)
    bag.write("/tf", (tfm._type, tf, tfm._md5sum, tfm), genpy.Time(6, 0), raw=True)
    bag.close()
    return open(path, "rb").read()


def killed(data, index_pos):
    """The bag as a recorder killed while writing its last chunk leaves it."""
    b = bytearray(data[:index_pos])
    at = b.index(b"index_pos=") + 10
    b[at:at + 8] = bytes(8)
    last = b.rindex(b"op=\x05") - 8  # python3-rosbag writes op first: header length, field length, op
    hlen = int.from_bytes(b[last:last + 4], "little")
    size = b.index(b"size=", last) + 5
    b[size:size + 4] = bytes(4)
    b[last + 4 + hlen:last + 8 + hlen] = bytes(4)
    return bytes(b)


def main():
    os.makedirs(OUT, exist_ok=True)
    tmp = os.path.join(OUT, "tmp.bag")
    for compression in ("none", "lz4", "bz2"):
        for threshold, tag in ((1 << 20, "one"), (64, "many")):
            data = small_bag(tmp, compression, threshold)
            name = "%s_%s_chunk" % (compression, tag)
            open(os.path.join(OUT, name + ".bag"), "wb").write(data)
            index_pos = int.from_bytes(data[data.index(b"index_pos=") + 10:][:8], "little")
            open(os.path.join(OUT, name + "_cut_mid.bag"), "wb").write(data[:(4096 + 13 + index_pos) // 2])
            open(os.path.join(OUT, name + "_no_index.bag"), "wb").write(data[:index_pos])
            if compression != "none":
                open(os.path.join(OUT, name + "_killed.bag"), "wb").write(killed(data, index_pos))
    open(os.path.join(OUT, "header_only.bag"), "wb").write(data[:4096 + 13 + 100][:4096])
    os.remove(tmp)


if __name__ == "__main__":
    main()
