#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets into tests/fuzz/corpus/<target>/ (deterministic;
the files are committed, this script only says where each came from).

PCD seeds: the canned cloud of data/canned, a crop of a recorded vine frame of data/vine (its
binary_compressed data decompressed, cut to a small window and compressed again), small clouds in
every DATA kind and field layout the reader converts, and the malformed cases the reader must
refuse: empty, random bytes, truncated data of each kind, headers that lie about POINTS, WIDTH,
HEIGHT, SIZE or the compressed sizes, missing lines and fields.
YAML seeds: the shipped configs and scenes, small valid ones, and broken ones.
"""
import os
import random
import struct
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT = os.path.join(ROOT, "tests", "fuzz", "corpus")


# ---- LZF (the compression of PCD binary_compressed), written from the format description:
# a control byte c < 32 starts a literal run of c+1 bytes; otherwise length = c >> 5 (7: one more
# length byte follows, added), offset = ((c & 31) << 8) + next byte + 1 back from the output end,
# copying length + 2 bytes.
def lzf_decompress(data, out_len):
    out = bytearray()
    i = 0
    while i < len(data):
        c = data[i]
        i += 1
        if c < 32:
            out += data[i:i + c + 1]
            i += c + 1
        else:
            length = c >> 5
            if length == 7:
                length += data[i]
                i += 1
            ref = len(out) - ((c & 31) << 8) - data[i] - 1
            i += 1
            for _ in range(length + 2):
                out.append(out[ref])
                ref += 1
    assert len(out) == out_len, (len(out), out_len)
    return bytes(out)


def lzf_compress(data):
    """Greedy LZF with a hash of the last position of each 3-byte prefix."""
    out = bytearray()
    lit = bytearray()
    last = {}
    i = 0
    n = len(data)

    def flush():
        nonlocal lit
        while lit:
            chunk = lit[:32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
            lit = lit[32:]

    while i < n:
        key = data[i:i + 3]
        ref = last.get(key) if len(key) == 3 else None
        if len(key) == 3:
            last[key] = i
        if ref is not None and 0 < i - ref <= 8192:
            length = 3
            max_len = min(264, n - i)
            while length < max_len and data[ref + length] == data[i + length]:
                length += 1
            flush()
            off = i - ref - 1
            code = length - 2
            if code < 7:
                out.append((code << 5) | (off >> 8))
            else:
                out.append((7 << 5) | (off >> 8))
                out.append(code - 7)
            out.append(off & 255)
            i += length
        else:
            lit.append(data[i])
            i += 1
    flush()
    assert lzf_decompress(bytes(out), n) == data
    return bytes(out)


# ---- PCD writing
FMT = {("F", 4): "f", ("F", 8): "d", ("U", 1): "B", ("U", 2): "H", ("U", 4): "I", ("U", 8): "Q",
       ("I", 1): "b", ("I", 2): "h", ("I", 4): "i", ("I", 8): "q"}


def header(fields, width, height, data, points=None, sizes=None, types=None, counts=None, extra=""):
    names = [f[0] for f in fields]
    sizes = sizes or [str(f[2]) for f in fields]
    types = types or [f[1] for f in fields]
    counts = counts or [str(f[3]) if len(f) > 3 else "1" for f in fields]
    points = width * height if points is None else points
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            f"FIELDS {' '.join(names)}\nSIZE {' '.join(sizes)}\nTYPE {' '.join(types)}\n"
            f"COUNT {' '.join(counts)}\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n"
            f"{extra}POINTS {points}\nDATA {data}\n").encode()


def values(fields, pts):
    """pts: list of tuples, one value per field element."""
    return pts


def pack_point(fields, p):
    b = b""
    k = 0
    for f in fields:
        count = f[3] if len(f) > 3 else 1
        for _ in range(count):
            b += struct.pack("<" + FMT[(f[1], f[2])], p[k])
            k += 1
    return b


def body_ascii(fields, pts):
    lines = []
    for p in pts:
        lines.append(" ".join(repr(v) if isinstance(v, float) else str(v) for v in p))
    return ("\n".join(lines) + "\n").encode()


def body_binary(fields, pts):
    return b"".join(pack_point(fields, p) for p in pts)


def body_compressed(fields, pts, lie_sizes=None):
    # binary_compressed stores the data field by field (all x, then all y, ...).
    soa = b""
    k = 0
    for f in fields:
        count = f[3] if len(f) > 3 else 1
        for _ in range(count):
            soa += b"".join(struct.pack("<" + FMT[(f[1], f[2])], p[k]) for p in pts)
            k += 1
    comp = lzf_compress(soa)
    sizes = lie_sizes or (len(comp), len(soa))
    return struct.pack("<II", *sizes) + comp


XYZRGBL = [("x", "F", 4), ("y", "F", 4), ("z", "F", 4), ("rgb", "F", 4), ("label", "U", 4)]


def rgb_float(r, g, b):
    return struct.unpack("<f", struct.pack("<I", (r << 16) | (g << 8) | b))[0]


def small_points(n, seed=3):
    rng = random.Random(seed)
    pts = []
    for i in range(n):
        x, y, z = (round(rng.uniform(-0.1, 0.1), 4), round(rng.uniform(-0.1, 0.1), 4),
                   round(rng.uniform(0.3, 0.6), 4))
        pts.append((x, y, z, rgb_float(rng.randrange(256), rng.randrange(256), rng.randrange(256)),
                    1 if i % 3 == 0 else 2))
    return pts


def read_vine_window(path, rows, cols):
    """A rows x cols window from the middle of a recorded binary_compressed vine frame."""
    raw = open(path, "rb").read()
    end = raw.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    hdr = raw[:end].decode()
    width = int(hdr.split("WIDTH ")[1].split()[0])
    height = int(hdr.split("HEIGHT ")[1].split()[0])
    comp, plain = struct.unpack("<II", raw[end:end + 8])
    soa = lzf_decompress(raw[end + 8:end + 8 + comp], plain)
    n = width * height
    planes = [soa[k * 4 * n:(k + 1) * 4 * n] for k in range(5)]
    r0, c0 = height // 2 - rows // 2, width // 2 - cols // 2
    pts = []
    for r in range(r0, r0 + rows):
        for c in range(c0, c0 + cols):
            i = r * width + c
            x, y, z = (struct.unpack("<f", planes[k][4 * i:4 * i + 4])[0] for k in range(3))
            rgba, label = (struct.unpack("<I", planes[k][4 * i:4 * i + 4])[0] for k in (3, 4))
            pts.append((x, y, z, rgba, label))
    return pts


def write(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def pcd_corpus():
    t = "fuzz_pcd"
    write(t, "canned_stalk_behind_leaf_ascii.pcd", open(os.path.join(ROOT, "data/canned/stalk_behind_leaf.pcd"), "rb").read())
    vine_fields = [("x", "F", 4), ("y", "F", 4), ("z", "F", 4), ("rgba", "U", 4), ("label", "U", 4)]
    vine = read_vine_window(os.path.join(ROOT, "data/vine/frame_0_start.pcd"), 12, 16)
    write(t, "vine_frame0_crop_binary_compressed.pcd", header(vine_fields, 16, 12, "binary_compressed") + body_compressed(vine_fields, vine))
    pts = small_points(12)
    write(t, "small_ascii.pcd", header(XYZRGBL, 12, 1, "ascii") + body_ascii(XYZRGBL, pts))
    write(t, "small_binary.pcd", header(XYZRGBL, 12, 1, "binary") + body_binary(XYZRGBL, pts))
    write(t, "small_binary_compressed.pcd", header(XYZRGBL, 12, 1, "binary_compressed") + body_compressed(XYZRGBL, pts))
    write(t, "organized_4x3_binary.pcd", header(XYZRGBL, 4, 3, "binary") + body_binary(XYZRGBL, pts))
    write(t, "zero_points_binary.pcd", header(XYZRGBL, 0, 1, "binary"))
    write(t, "zero_points_binary_compressed.pcd", header(XYZRGBL, 0, 1, "binary_compressed"))
    # Field layouts the reader converts: xyz only, doubles, small integer labels, padding with COUNT.
    xyz = [("x", "F", 4), ("y", "F", 4), ("z", "F", 4)]
    write(t, "xyz_only_ascii.pcd", header(xyz, 3, 1, "ascii") + b"0.1 0.2 0.5\nnan nan nan\n0 0 0\n")
    mixed = [("x", "F", 8), ("y", "F", 8), ("z", "F", 8), ("label", "I", 2), ("_", "U", 1, 3), ("rgba", "U", 4)]
    mpts = [(0.1, -0.2, 0.7, 1, 0, 0, 0, 0xFF00FF), (0.0, 0.0, 0.4, -3, 1, 2, 3, 7)]
    write(t, "mixed_types_binary.pcd", header(mixed, 2, 1, "binary") + body_binary(mixed, mpts))
    write(t, "mixed_types_binary_compressed.pcd", header(mixed, 2, 1, "binary_compressed") + body_compressed(mixed, mpts))
    write(t, "mixed_types_ascii.pcd", header(mixed, 2, 1, "ascii") + body_ascii(mixed, mpts))
    lf = [("x", "F", 4), ("y", "F", 4), ("z", "F", 4), ("label", "F", 4)]
    write(t, "float_label_binary.pcd", header(lf, 2, 1, "binary") + body_binary(lf, [(0.1, 0.1, 0.5, 1.0), (0.2, 0.1, 0.5, -1.0)]))
    # Malformed.
    write(t, "empty.pcd", b"")
    write(t, "random_bytes.bin", bytes(random.Random(11).randrange(256) for _ in range(256)))
    comp = header(XYZRGBL, 12, 1, "binary_compressed") + body_compressed(XYZRGBL, pts)
    write(t, "truncated_binary_compressed.pcd", comp[:len(comp) - 40])
    write(t, "truncated_binary_compressed_in_size_words.pcd", comp[:comp.index(b"DATA") + 20])
    binary = header(XYZRGBL, 12, 1, "binary") + body_binary(XYZRGBL, pts)
    write(t, "truncated_binary.pcd", binary[:len(binary) - 7])
    asc = header(XYZRGBL, 12, 1, "ascii") + body_ascii(XYZRGBL, pts)
    write(t, "truncated_ascii.pcd", asc[:len(asc) - 30])
    write(t, "points_lies_binary.pcd", header(XYZRGBL, 12, 1, "binary", points=1000) + body_binary(XYZRGBL, pts))
    write(t, "width_lies_binary.pcd", header(XYZRGBL, 100000, 1, "binary") + body_binary(XYZRGBL, pts))
    write(t, "height_zero.pcd", header(XYZRGBL, 12, 0, "binary", points=12) + body_binary(XYZRGBL, pts))
    write(t, "size_lies_binary.pcd", header(XYZRGBL, 12, 1, "binary", sizes=["8", "8", "8", "4", "4"]) + body_binary(XYZRGBL, pts))
    write(t, "size_count_mismatch.pcd", header(XYZRGBL, 12, 1, "binary", sizes=["4", "4", "4"]) + body_binary(XYZRGBL, pts))
    write(t, "count_huge_binary_compressed.pcd", header(XYZRGBL, 12, 1, "binary_compressed", counts=["1", "1", "1", "1", "1000"]) + body_compressed(XYZRGBL, pts))
    write(t, "compressed_sizes_lie_up.pcd", header(XYZRGBL, 12, 1, "binary_compressed") + body_compressed(XYZRGBL, pts, lie_sizes=(4000, 240)))
    write(t, "compressed_sizes_lie_plain.pcd", header(XYZRGBL, 12, 1, "binary_compressed") + body_compressed(XYZRGBL, pts, lie_sizes=(100, 10**9)))
    good = body_compressed(XYZRGBL, pts)
    write(t, "compressed_corrupt_backref.pcd", header(XYZRGBL, 12, 1, "binary_compressed") + good[:8] + b"\xff\xff\xff" + good[11:])
    write(t, "missing_fields.pcd", header(XYZRGBL, 12, 1, "binary").replace(b"FIELDS x y z rgb label\n", b"") + body_binary(XYZRGBL, pts))
    write(t, "missing_points.pcd", header(XYZRGBL, 12, 1, "binary").replace(b"POINTS 12\n", b"") + body_binary(XYZRGBL, pts))
    write(t, "missing_data_line.pcd", header(XYZRGBL, 12, 1, "binary").replace(b"DATA binary\n", b""))
    write(t, "data_unknown_kind.pcd", header(XYZRGBL, 12, 1, "zlib") + body_binary(XYZRGBL, pts))
    write(t, "no_xyz_fields.pcd", header([("a", "F", 4), ("b", "F", 4)], 2, 1, "ascii") + b"1 2\n3 4\n")
    write(t, "bad_type_size.pcd", header(XYZRGBL, 12, 1, "binary", types=["F", "F", "F", "F", "X"]) + body_binary(XYZRGBL, pts))
    write(t, "ascii_garbage_values.pcd", header(xyz, 2, 1, "ascii") + b"0.1 abc 0.5\n1e999 -1e999 0x10\n")
    write(t, "ascii_too_few_values.pcd", header(XYZRGBL, 3, 1, "ascii") + b"0.1 0.2\n0.3\n\n")
    write(t, "header_binary_bytes.pcd", b"VERSION 0.7\nFIELDS x\x00 y z\n")
    write(t, "rgb_wrong_size.pcd", header([("x", "F", 4), ("y", "F", 4), ("z", "F", 4), ("rgb", "U", 2)], 1, 1, "ascii") + b"0 0 1 7\n")


def yaml_corpus():
    t = "fuzz_control_yaml"
    write(t, "canned_velocity.yaml", open(os.path.join(ROOT, "data/canned/velocity.yaml"), "rb").read())
    write(t, "all_keys.yaml", "d_c: 0.001\nd_0: 0.01\nk: 0.05\nk_p: 5\nk_o: 5\nroi_radius: 0.4\nr_hat_min: 1e-4\nlever_min: 1e-3\nroi: [0, 0, 0.5]\n")
    write(t, "flow_map.yaml", "{k: 0.1, roi: [0.1, -0.2, 0.3]}\n")
    write(t, "empty.yaml", "")
    write(t, "comment_only.yaml", "# nothing\n")
    write(t, "not_a_map.yaml", "- 1\n- 2\n")
    write(t, "scalar.yaml", "42\n")
    write(t, "unknown_key.yaml", "kp: 5\n")
    write(t, "roi_short.yaml", "roi: [1, 2]\n")
    write(t, "roi_nested.yaml", "roi: [[1], 2, 3]\n")
    write(t, "not_number.yaml", "k: fast\n")
    write(t, "nan_inf.yaml", "k: .nan\nd_0: .inf\n")
    write(t, "hex_octal.yaml", "k: 0x10\nk_p: 0o17\nk_o: 1_000\n")
    write(t, "anchor_alias.yaml", "k: &a 0.5\nk_p: *a\nroi: &r [1, 2, 3]\n")
    write(t, "map_key.yaml", "? [a, b]\n: 1\n")
    write(t, "tags.yaml", "k: !!float 0.5\nk_p: !!str 5\nk_o: !custom 3\n")
    write(t, "multi_doc.yaml", "k: 1\n---\nk: 2\n")
    write(t, "unterminated.yaml", "roi: [1, 2\nk: 'abc\n")
    write(t, "deep_nesting.yaml", "roi: " + "[" * 200 + "]" * 200 + "\n")
    write(t, "bad_indent.yaml", "k: 1\n  k_p: 2\n")
    write(t, "duplicate_key.yaml", "k: 1\nk: 2\n")
    write(t, "binary.yaml", bytes(random.Random(5).randrange(256) for _ in range(96)))

    t = "fuzz_scene_yaml"
    write(t, "vine_scene.yaml", open(os.path.join(ROOT, "data/vine/scene.yaml"), "rb").read())
    stalk = "stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}\n"
    write(t, "stalk_only.yaml", stalk)
    write(t, "pose_start.yaml", stalk + "approach_start: {pose: [0.05, -0.95, 1.2, 1.5708, 0, 0]}\n")
    write(t, "small_scene.yaml", stalk + "canes:\n  - {p0: [-0.9, 0, 1.29], p1: [0.9, 0, 1.31], radius: 0.015}\n"
          "cluster: {top: [0.003, 0, 1.23], berries: 5, seed: 2}\nwind: {amplitude: 0.1, frequency: 1}\n"
          "leaves:\n  - {base: [0, -0.01, 1.29], stem: [0, -0.07, -0.03], axis: [0, 0, -1], normal: [0, -1, 0], length: 0.12, width: 0.12}\n"
          "roi_radius: 0.3\napproach_start: {eye: [0, -0.9, 1.2], target: [0, 0, 1.2]}\n")
    write(t, "missing_stalk.yaml", "roi_radius: 0.4\n")
    write(t, "stalk_bad_vector.yaml", "stalk: {p0: [0, 0], p1: [0, 0, 1], radius: 0.004}\n")
    write(t, "stalk_zero_length.yaml", "stalk: {p0: [0, 0, 1], p1: [0, 0, 1], radius: 0.004}\n")
    write(t, "negative_radius.yaml", "stalk: {p0: [0, 0, 1], p1: [0, 0, 1.1], radius: -1}\n")
    write(t, "color_out_of_range.yaml", stalk + "canes: [{p0: [0, 0, 1], p1: [1, 0, 1], radius: 0.01, color: [300, -1, 2.5]}]\n")
    write(t, "berries_huge.yaml", stalk + "cluster: {top: [0, 0, 1.2], berries: 1e12, seed: -4}\n")
    write(t, "pose_and_eye.yaml", stalk + "approach_start: {pose: [0, 0, 0, 0, 0, 0], eye: [0, -1, 1]}\n")
    write(t, "leaves_not_list.yaml", stalk + "leaves: {base: 1}\n")
    write(t, "leaf_missing_key.yaml", stalk + "leaves:\n  - {base: [0, 0, 1], stem: [0, -0.05, 0]}\n")
    write(t, "unknown_key.yaml", stalk + "sun: [1, 2, 3]\n")
    write(t, "nan_values.yaml", "stalk: {p0: [.nan, 0, 1], p1: [0, .inf, 1], radius: 0.004}\n")
    write(t, "empty.yaml", "")
    write(t, "not_a_map.yaml", "[1, 2, 3]\n")
    write(t, "deep_nesting.yaml", "stalk: " + "{a: " * 100 + "1" + "}" * 100 + "\n")
    write(t, "anchors.yaml", "stalk: &s {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}\ncanes: [*s, *s]\nwires: [*s]\n")


def cli_corpus():
    t = "fuzz_cli_numbers"
    # The first byte is the mode: 0 = one number, n = a list of n (mod 8).
    seeds = {"roi": (3, "0,0,0.5"), "q": (6, "0,-1.5708,1.5708,0,1.5708,0"), "wind": (2, "0.08,0.5"),
             "base": (4, "0,0,0,0"), "dt": (0, "0.002"), "exp": (0, "-1.5e-3"), "plus": (1, "+7"),
             "empty": (3, ""), "commas": (3, ",,"), "too_many": (2, "1,2,3"), "too_few": (6, "1,2"),
             "overflow": (0, "1e999"), "underflow": (0, "1e-400"), "nan": (3, "nan,inf,1"), "hex": (0, "0x1p3"),
             "spaces": (3, " 1, 2 ,3"), "trailing_comma": (3, "1,2,3,"), "signs": (0, "+-1"), "dots": (0, "1.2.3"),
             "newline": (2, "1,\n2"), "long": (0, "1" * 80)}
    for name, (mode, text) in seeds.items():
        write(t, name + ".txt", bytes([mode]) + text.encode())


def main():
    pcd_corpus()
    yaml_corpus()
    cli_corpus()
    total = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(OUT) for f in fs)
    print(f"corpus: {total} bytes in {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
