#!/usr/bin/env python3
"""Where the views are that unveil the stalk, near the view a closed loop ended at.

Reads the recording of `unveil vine --random-scene S --out DIR` (frames.csv: the camera pose of
each frame; summary.json: the ROI centre), renders the scene again (`unveil render --every 5`,
at the last frame's wind time) from views on the sphere about the ROI centre through the final
camera position, looking at the centre, at azimuth and elevation offsets of -20..20 degrees in
steps of 4, and prints the final fraction, the best one found with its offsets, and how many
views within 4, 8 and 20 degrees show 0.9 or more of the stalk.
    tests/bench/views_near_final.py SEED DIR [UNVEIL]     (UNVEIL: default build/bin/unveil)
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile


def main():
    seed, rec = sys.argv[1], sys.argv[2]
    unveil = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(__file__), "../../build/bin/unveil")
    last = list(csv.DictReader(open(os.path.join(rec, "frames.csv"))))[-1]
    c = json.load(open(os.path.join(rec, "summary.json")))["roi_center_world"]
    v = [float(last[k]) - c[i] for i, k in enumerate("xyz")]
    radius = math.sqrt(sum(x * x for x in v))
    az0, el0 = math.atan2(v[1], v[0]), math.asin(v[2] / radius)
    with tempfile.TemporaryDirectory() as tmp:
        def fraction(daz, delv):
            az, el = az0 + math.radians(daz), el0 + math.radians(delv)
            eye = [c[0] + radius * math.cos(el) * math.cos(az), c[1] + radius * math.cos(el) * math.sin(az),
                   c[2] + radius * math.sin(el)]
            out = subprocess.run([unveil, "render", "--random-scene", seed, "--look-at", ",".join("%.6f" % x for x in eye),
                                  "--target", ",".join("%.6f" % x for x in c), "--time", last["t_capture"], "--every", "5",
                                  os.path.join(tmp, "view.pcd")], capture_output=True, text=True, check=True)
            return json.loads(out.stdout)["visible_fraction"]
        views = [(fraction(a, e), a, e) for a in range(-20, 21, 4) for e in range(-20, 21, 4)]
    best = max(views)
    within = {w: sum(1 for f, a, e in views if f >= 0.9 and abs(a) <= w and abs(e) <= w) for w in (4, 8, 20)}
    print("seed %s: final %.3f at %.3f m, elevation %.1f deg; best %.3f at azimuth %+d, elevation %+d deg; "
          ">= 0.9 within 4 deg: %d of 9, within 8: %d of 25, within 20: %d of %d"
          % (seed, float(last["visible_fraction"]), radius, math.degrees(el0), best[0], best[1], best[2],
             within[4], within[8], within[20], len(views)))


if __name__ == "__main__":
    main()
