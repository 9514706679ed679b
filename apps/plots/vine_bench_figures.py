#!/usr/bin/env python3
"""Figures of a vine benchmark (`unveil vine-bench --out DIR`). Reads DIR/scenes.csv and
DIR/visible.csv (or the concatenated CSVs of its shards) and writes, atomically (temporary name,
then rename), into DIR:
  final_visible_hist.png  histogram of the final visible fraction (full-resolution truth) over the
                          scenes, with the unveiled (0.9) and lost (0.05) thresholds; with a
                          ceiling column, the ceilings' histogram over it;
  visible_over_time.png   truth visible fraction per frame (rendered pixels) over time, one line
                          per scene, coloured unveiled / lost / other, and the median over scenes.
Usage: vine_bench_figures.py DIR
"""
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# matplotlib (Agg), numpy and the atomic PNG writer of the single-run figures.
from vine_figures import np, plt, save  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__.strip().splitlines()[-1])
    d = sys.argv[1]
    scenes = read_rows(os.path.join(d, "scenes.csv"))
    visible = read_rows(os.path.join(d, "visible.csv"))
    if not scenes:
        sys.exit("vine_bench_figures.py: %s has no scene rows" % os.path.join(d, "scenes.csv"))
    controller = scenes[0]["controller"]
    final = np.array([float(r["final_visible"]) for r in scenes])
    status = {}
    for r in scenes:
        status[r["seed"]] = "unveiled" if r["unveiled"] == "1" else ("lost" if r["lost"] == "1" else "other")
    colours = {"unveiled": "tab:green", "lost": "tab:red", "other": "tab:gray"}

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    bins = np.linspace(0.0, 1.0, 21)
    ax.hist(final, bins=bins, color="tab:blue", alpha=0.8, label="final (%s)" % controller)
    if "ceiling" in scenes[0]:
        ceil = np.array([float(r["ceiling"]) for r in scenes])
        ax.hist(ceil, bins=bins, histtype="step", color="black", linewidth=1.5, label="ceiling (best reachable view)")
    ax.axvline(0.9, color="tab:green", linestyle="--", linewidth=1, label="unveiled >= 0.9")
    ax.axvline(0.05, color="tab:red", linestyle="--", linewidth=1, label="lost < 0.05")
    ax.set_xlabel("visible fraction of the stalk at the end (full-resolution truth)")
    ax.set_ylabel("scenes")
    ax.set_title("%d scenes, %s controller: mean %.3f" % (len(final), controller, final.mean()))
    ax.legend(fontsize=8)
    save(fig, os.path.join(d, "final_visible_hist.png"))

    by_seed = {}
    for r in visible:
        by_seed.setdefault(r["seed"], ([], []))
        by_seed[r["seed"]][0].append(float(r["t"]))
        by_seed[r["seed"]][1].append(float(r["visible_fraction"]))
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for seed, (t, v) in by_seed.items():
        ax.plot(t, v, color=colours[status.get(seed, "other")], linewidth=0.7, alpha=0.6)
    lengths = {len(t) for t, _ in by_seed.values()}
    if len(lengths) == 1 and by_seed:  # every scene has the same frame times: the median over scenes
        t0 = next(iter(by_seed.values()))[0]
        med = np.median(np.array([v for _, v in by_seed.values()]), axis=0)
        ax.plot(t0, med, color="black", linewidth=2, label="median over scenes")
    for k, c in colours.items():
        ax.plot([], [], color=c, label=k)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("visible fraction (truth, rendered pixels)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("visible fraction over time, %s controller" % controller)
    ax.legend(fontsize=8, loc="best")
    save(fig, os.path.join(d, "visible_over_time.png"))


if __name__ == "__main__":
    main()
