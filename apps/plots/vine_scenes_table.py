#!/usr/bin/env python3
"""The paper's controller against reach-only (v_c1 alone) over random vine
scenes. Runs `unveil vine --random-scene S --controller C --quiet` for S = FIRST..FIRST+N-1 and both
controllers, keeps each run's summary JSON in CACHE/C_S.json (a rerun skips the runs already there,
so an interrupted table resumes), and prints a markdown table:

  share of runs that end inside the ROI (distance <= r + 5 mm) and centred (theta < 0.05 rad),
  final visible fraction of the stalk (renderer's truth, mean and worst), time to settle (mean over
  the runs that settle, and how many never do), worst pipeline time, worst wall time.

Usage: vine_scenes_table.py [--unveil EXE] [--scenes N] [--first S] [--cache DIR] [--duration T]
                            [-- extra unveil vine options]
Example (the table of docs/results.md):
  nice -n 5 apps/plots/vine_scenes_table.py --unveil build/bin/unveil --scenes 20 --cache out/vine_table
"""
import argparse
import json
import os
import subprocess
import sys

TOL_M = 0.005      # "inside the ROI": distance <= r + a few mm
THETA_RAD = 0.05   # "centred": theta below 0.05 rad


def run(exe, seed, controller, duration, extra, cache):
    path = os.path.join(cache, "%s_%d.json" % (controller, seed))
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    cmd = [exe, "vine", "--random-scene", str(seed), "--controller", controller, "--duration", str(duration),
           "--quiet"] + extra
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit("vine_scenes_table.py: %s failed (%d): %s" % (" ".join(cmd), p.returncode, p.stderr.strip()))
    j = json.loads(p.stdout)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(j, f)
    os.replace(tmp, path)
    return j


def ok(j):
    return j["final_distance_m"] <= j["roi_radius_m"] + TOL_M and j["final_theta_rad"] < THETA_RAD


def row(name, runs):
    n = len(runs)
    fr = [j["final_visible_fraction"] for j in runs]
    settle = [j["time_settle_s"] for j in runs if j["time_settle_s"] >= 0]
    never = n - len(settle)
    settle_txt = ("%.2f s" % (sum(settle) / len(settle)) if settle else "-") + (" (%d never)" % never if never else "")
    return "| %s | %d | %d / %d | %.3f | %.3f | %s | %.0f ms | %.1f s |" % (
        name, n, sum(ok(j) for j in runs), n, sum(fr) / n, min(fr), settle_txt,
        max(j["max_pipeline_ms"] for j in runs), max(j["wall_s"] for j in runs))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--unveil", default=os.environ.get("UNVEIL", "build/bin/unveil"))
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--cache", default="out/vine_table")
    ap.add_argument("extra", nargs="*", help="more `unveil vine` options (after --)")
    a = ap.parse_args()
    os.makedirs(a.cache, exist_ok=True)
    seeds = range(a.first, a.first + a.scenes)
    res = {}
    for c in ("paper", "reach-only"):
        res[c] = []
        for s in seeds:
            j = run(a.unveil, s, c, a.duration, a.extra, a.cache)
            res[c].append(j)
            print("%-10s scene %3d: distance %.3f m, theta %.3f rad, visible %d -> %d, fraction %.3f, settle %.2f s"
                  % (c, s, j["final_distance_m"], j["final_theta_rad"], j["visible_first_detection"], j["visible_final"],
                     j["final_visible_fraction"], j["time_settle_s"]), file=sys.stderr)
    print("| controller | runs | inside ROI and centred | final visible fraction, mean | worst | time to settle, mean |"
          " worst pipeline time | worst wall time |")
    print("|---|---|---|---|---|---|---|---|")
    for c in ("paper", "reach-only"):
        print(row(c, res[c]))
    wins = sum(p["final_visible_fraction"] > r["final_visible_fraction"] + 0.05 for p, r in zip(res["paper"], res["reach-only"]))
    loss = sum(p["final_visible_fraction"] < r["final_visible_fraction"] - 0.05 for p, r in zip(res["paper"], res["reach-only"]))
    print("\nscenes %d-%d, %.0f s each; paper ahead of reach-only by > 0.05 of the stalk on %d scenes, behind on %d"
          % (a.first, a.first + a.scenes - 1, a.duration, wins, loss))


if __name__ == "__main__":
    main()
