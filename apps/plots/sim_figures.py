#!/usr/bin/env python3
"""Figures of `unveil sim --out DIR` (Section V of the paper): called by the tool with the files it
wrote. Writes, atomically (temporary name, then rename):
  fig4_scene.png      a Fig. 4-like scene: obstacles, the OOI (visible part at the end in red),
                      the camera path;
  fig5a_visible.png   Fig. 5a: histograms of the initial and final visible percentage;
  fig5b_duration.png  Fig. 5b: histogram of the durations (settled scenes).
"""
import argparse
import csv
import json
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:  # the tool checks first; this is for direct use
    sys.exit("sim_figures.py: needs matplotlib (%s); on Debian: apt-get install python3-matplotlib" % e)


def save(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def read_rows(path):
    with open(path, newline="") as f:
        text = f.read()
    lines = text.splitlines()
    if not lines:
        return []
    header = ("scene,controller,initial_visible,final_visible,success,settled,duration_s,path_length_m,"
              "final_distance_roi_m,max_distance_roi_m,stayed_in_roi,end_time_s,steps,v_c2_evaluations,"
              "clamped_evaluations")
    if not lines[0].startswith("scene,"):  # a shard after the first has no header line
        lines.insert(0, header)
    return list(csv.DictReader(lines))


def sphere(ax, c, r, color):
    import numpy as np
    u = np.linspace(0, 2 * math.pi, 24)
    v = np.linspace(0, math.pi, 12)
    x = c[0] + r * np.outer(np.cos(u), np.sin(v))
    y = c[1] + r * np.outer(np.sin(u), np.sin(v))
    z = c[2] + r * np.outer(np.ones_like(u), np.cos(v))
    ax.plot_surface(x, y, z, color=color, alpha=0.35, linewidth=0)


def fig4(scene, out):
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for c in scene["obstacles"]:
        sphere(ax, c, scene["visibility_radius"], "tab:blue")
    ooi = scene["ooi"]
    ax.plot([p[0] for p in ooi], [p[1] for p in ooi], [p[2] for p in ooi], color="black", lw=2, label="OOI")
    vis = [p for p, m in zip(ooi, scene["final_visible_mask"]) if m]
    if vis:
        ax.scatter([p[0] for p in vis], [p[1] for p in vis], [p[2] for p in vis], color="red", s=6,
                   label="visible at the end")
    path = scene["path"]
    ax.plot([p[1] for p in path], [p[2] for p in path], [p[3] for p in path], color="tab:green", lw=1.5,
            label="camera path")
    ax.scatter([path[0][1]], [path[0][2]], [path[0][3]], color="tab:green", marker="o", s=20)
    ax.scatter([path[-1][1]], [path[-1][2]], [path[-1][3]], color="tab:green", marker="^", s=30)
    # equal scale on the three axes, so that spheres look like spheres
    pts = [p[1:4] for p in path] + ooi + scene["obstacles"]
    lo = [min(p[k] for p in pts) - 0.2 for k in range(3)]
    hi = [max(p[k] for p in pts) + 0.2 for k in range(3)]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect([hi[k] - lo[k] for k in range(3)])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    dur = scene.get("duration_s")
    ax.set_title("scene %d (%s): visible %.0f %% -> %.0f %%%s" % (
        scene["scene"], scene["controller"], 100 * scene["initial_visible"], 100 * scene["final_visible"],
        "" if dur is None else ", %.2f s" % dur))
    ax.legend(loc="upper left", fontsize=8)
    save(fig, os.path.join(out, "fig4_scene.png"))


def fig5(rows, out):
    ini = [100 * float(r["initial_visible"]) for r in rows]
    fin = [100 * float(r["final_visible"]) for r in rows]
    ctrl = rows[0]["controller"] if rows else "?"
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    bins = [i * 5 for i in range(21)]
    ax[0].hist(ini, bins=bins, color="tab:gray", edgecolor="black")
    ax[0].set_title("initial, mean %.2f %%" % (sum(ini) / max(len(ini), 1)))
    ax[1].hist(fin, bins=bins, color="tab:red", edgecolor="black")
    ax[1].set_title("final (%s), mean %.2f %%" % (ctrl, sum(fin) / max(len(fin), 1)))
    for a in ax:
        a.set_xlabel("visible OOI [%]")
    ax[0].set_ylabel("scenes")
    fig.suptitle("Fig. 5a: visible percentage of the OOI, %d scenes" % len(rows))
    save(fig, os.path.join(out, "fig5a_visible.png"))

    dur = [float(r["duration_s"]) for r in rows if r["settled"] == "1"]
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    if dur:
        ax.hist(dur, bins=30, color="tab:blue", edgecolor="black")
        ax.set_title("Fig. 5b: duration (%s), mean %.2f s, %d of %d settled" % (ctrl, sum(dur) / len(dur),
                                                                              len(dur), len(rows)), fontsize=9)
    else:
        ax.set_title("Fig. 5b: no scene settled")
    ax.set_xlabel("duration [s]")
    ax.set_ylabel("scenes")
    save(fig, os.path.join(out, "fig5b_duration.png"))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--csv", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = read_rows(a.csv)
    fig5(rows, a.out)
    if os.path.exists(a.scene):
        with open(a.scene) as f:
            fig4(json.load(f), a.out)


if __name__ == "__main__":
    main()
