#!/usr/bin/env python3
"""Figures of a recorded vine run (`unveil vine --out DIR`, Section VI of the paper). Reads
DIR/summary.json, frames.csv, joints.csv, scene.yaml and the first and last frames/NNNNNN.pcd, and
writes, atomically (temporary name, then rename), into DIR:
  fig7_views.png     Fig. 7: initial and final camera view (the 5x undersampled frame, stretched
                     back to 1280x720), the stalk (OOI) highlighted;
  fig8a_path.png     Fig. 8a: camera path in 3D with the ROI sphere and the 0.5 m detection sphere;
  fig8b_visible.png  Fig. 8b: OOI points the pipeline found, per frame, over time;
  fig9_distance.png  Fig. 9: distance to the ROI centre and k_o * theta over time.
Usage: vine_figures.py DIR
"""
import csv
import json
import math
import os
import re
import struct
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:
    sys.exit("vine_figures.py: needs matplotlib and numpy (%s); on Debian: apt-get install python3-matplotlib" % e)


def save(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def lzf_decompress(src, out_len):
    """LZF (liblzf) decompression, as PCL's binary_compressed uses it."""
    out = bytearray(out_len)
    ip = op = 0
    n = len(src)
    while ip < n:
        ctrl = src[ip]
        ip += 1
        if ctrl < 32:  # literal run of ctrl + 1 bytes
            ln = ctrl + 1
            out[op:op + ln] = src[ip:ip + ln]
            ip += ln
            op += ln
        else:  # back reference
            ln = ctrl >> 5
            ref = op - ((ctrl & 0x1F) << 8) - 1
            if ln == 7:
                ln += src[ip]
                ip += 1
            ref -= src[ip]
            ip += 1
            ln += 2
            if ref + ln <= op:
                out[op:op + ln] = out[ref:ref + ln]
                op += ln
            else:  # overlapping copy, byte by byte
                for _ in range(ln):
                    out[op] = out[ref]
                    op += 1
                    ref += 1
    if op != out_len:
        raise ValueError("LZF: %d bytes, want %d" % (op, out_len))
    return bytes(out)


def read_pcd(path):
    """x y z rgb label of a PCD (binary or binary_compressed) as numpy arrays, plus width, height."""
    with open(path, "rb") as f:
        data = f.read()
    header = {}
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("ascii").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, _, rest = line.partition(" ")
        header[key.upper()] = rest.split()
        if key.upper() == "DATA":
            break
    fields = header["FIELDS"]
    sizes = [int(s) for s in header["SIZE"]]
    types = header["TYPE"]
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    width, height = int(header["WIDTH"][0]), int(header["HEIGHT"][0])
    npts = int(header["POINTS"][0])
    kind = header["DATA"][0]
    dt = {("F", 4): "<f4", ("F", 8): "<f8", ("U", 4): "<u4", ("I", 4): "<i4", ("U", 1): "u1", ("U", 2): "<u2"}
    cols = {}
    if kind == "binary_compressed":
        csize, usize = struct.unpack("<II", data[pos:pos + 8])
        raw = lzf_decompress(data[pos + 8:pos + 8 + csize], usize)
        off = 0
        for name, s, t, c in zip(fields, sizes, types, counts):
            ln = npts * s * c
            cols[name] = np.frombuffer(raw[off:off + ln], dtype=dt[(t, s)])
            off += ln
    elif kind == "binary":
        rec = np.dtype([(name, dt[(t, s)]) for name, s, t in zip(fields, sizes, types)])
        arr = np.frombuffer(data[pos:pos + npts * rec.itemsize], dtype=rec)
        cols = {name: arr[name] for name in fields}
    else:
        raise ValueError("%s: DATA %s not supported here" % (path, kind))
    rgb = cols.get("rgb", cols.get("rgba"))
    if rgb is not None and rgb.dtype != np.uint32:
        rgb = rgb.view(np.uint32)
    return cols["x"], cols["y"], cols["z"], rgb, cols.get("label"), width, height


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def col(rows, name):
    return np.array([float(r[name]) for r in rows])


def stalk_of_scene(path):
    """The stalk's end points from scene.yaml (its one-line flow mapping)."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith("stalk:"):
                    p0 = re.search(r"p0:\s*\[([^\]]*)\]", line).group(1)
                    p1 = re.search(r"p1:\s*\[([^\]]*)\]", line).group(1)
                    return (np.array([float(v) for v in p0.split(",")]), np.array([float(v) for v in p1.split(",")]))
    except (OSError, AttributeError, ValueError):
        pass
    return None


def view_image(path):
    x, y, z, rgb, label, w, h = read_pcd(path)
    r = ((rgb >> 16) & 0xFF).reshape(h, w)
    g = ((rgb >> 8) & 0xFF).reshape(h, w)
    b = (rgb & 0xFF).reshape(h, w)
    img = np.stack([r, g, b], axis=-1).astype(np.float32) / 255.0
    valid = ((x != 0) | (y != 0) | (z != 0)) & np.isfinite(z)
    img[~valid.reshape(h, w)] = (0.85, 0.9, 1.0)  # no depth: pale sky
    dist = np.sqrt(x.astype(np.float64) ** 2 + y.astype(np.float64) ** 2 + z.astype(np.float64) ** 2)
    stalk = (label == 1) & valid if label is not None else np.zeros_like(valid)
    near = stalk & (dist <= 0.5)
    # The stalk highlighted: bright yellow where the pipeline can see it (within 0.5 m), cyan beyond.
    img[near.reshape(h, w)] = (1.0, 0.95, 0.0)
    img[(stalk & ~near).reshape(h, w)] = (0.0, 0.9, 1.0)
    return img, int(near.sum()), int(stalk.sum())


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: vine_figures.py DIR")
    d = sys.argv[1]
    with open(os.path.join(d, "summary.json")) as f:
        summary = json.load(f)
    setup = summary["setup"]
    frames = read_csv(os.path.join(d, "frames.csv"))
    joints = read_csv(os.path.join(d, "joints.csv"))
    r = setup["roi_radius"]
    k_o = setup["k_o"]
    roi = np.array(setup["roi_center_world"])
    title = "%s controller, %s" % (setup["controller"], setup["scene"])

    # Fig. 7: initial and final camera view.
    recorded = [f for f in frames if f["file"]]
    if recorded:
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
        for ax, fr, name in zip(axes, (recorded[0], recorded[-1]), ("initial", "final")):
            img, near, total = view_image(os.path.join(d, fr["file"]))
            ax.imshow(img, extent=(0, img.shape[1] * setup["every"], img.shape[0], 0), interpolation="nearest")
            ax.set_title("(%s) %s view, t = %.2f s: %s OOI points detected" % ("a" if name == "initial" else "b", name,
                                                                            float(fr["t_capture"]), fr["n"]))
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle("Fig. 7: camera views (stalk: yellow within the 0.5 m detection range, cyan beyond) - " + title,
                     fontsize=9)
        save(fig, os.path.join(d, "fig7_views.png"))

    # Fig. 8a: camera path with the ROI and detection spheres.
    px, py, pz = col(joints, "x"), col(joints, "y"), col(joints, "z")
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(111, projection="3d")
    u, v = np.mgrid[0:2 * np.pi:30j, 0:np.pi:16j]

    def sphere(c, rad, color, label):
        ax.plot_wireframe(c[0] + rad * np.cos(u) * np.sin(v), c[1] + rad * np.sin(u) * np.sin(v), c[2] + rad * np.cos(v),
                          color=color, linewidth=0.3, alpha=0.5, label=label)

    sphere(roi, r, "tab:blue", "ROI, r = %.2f m" % r)
    stalk = stalk_of_scene(os.path.join(d, "scene.yaml"))
    if stalk is not None:
        sc = 0.5 * (stalk[0] + stalk[1])
        sphere(sc, setup["ooi_range_m"], "tab:red", "detection range %.1f m" % setup["ooi_range_m"])
        ax.plot([stalk[0][0], stalk[1][0]], [stalk[0][1], stalk[1][1]], [stalk[0][2], stalk[1][2]], color="red", linewidth=3)
    ax.plot(px, py, pz, color="black", linewidth=1.5, label="camera path")
    ax.scatter([px[0]], [py[0]], [pz[0]], color="green", s=30, label="start")
    ax.scatter([px[-1]], [py[-1]], [pz[-1]], color="black", s=30, marker="x", label="end")
    allp = np.concatenate([np.stack([px, py, pz], 1), (roi + 0.55)[None, :], (roi - 0.55)[None, :]])
    mid = 0.5 * (allp.max(0) + allp.min(0))
    half = 0.5 * (allp.max(0) - allp.min(0)).max()
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Fig. 8a: path of the in-hand camera - " + title, fontsize=9)
    save(fig, os.path.join(d, "fig8a_path.png"))

    # Fig. 8b: visible OOI points over time.
    t_f = col(frames, "t_capture")
    n_f = col(frames, "n")
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.plot(t_f, n_f, color="tab:red", linewidth=1.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("visible OOI points")
    ax.set_title("Fig. 8b: number of visible points of the stalk (5x undersampled) - " + title, fontsize=9)
    ax.grid(alpha=0.3)
    save(fig, os.path.join(d, "fig8b_visible.png"))

    # Fig. 9: distance to the ROI centre and k_o * theta.
    t_j = col(joints, "t")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True)
    a1.plot(t_j, col(joints, "distance_m"), color="black")
    a1.axhline(r, color="tab:blue", linestyle="--", linewidth=1, label="r = %.2f m" % r)
    a1.set_ylabel("||p_r|| [m]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(t_j, k_o * col(joints, "theta_rad"), color="tab:orange")
    a2.set_ylabel("k_o theta [rad/s]")
    a2.set_xlabel("t [s]")
    a2.grid(alpha=0.3)
    a1.set_title("Fig. 9: distance from the centre of the ROI and centring error - " + title, fontsize=9)
    save(fig, os.path.join(d, "fig9_distance.png"))


if __name__ == "__main__":
    main()
