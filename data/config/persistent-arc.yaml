# persistent-unveil with the search on a level arc around the row (docs/controller.md, "The search
# on a level arc around the row" and "The arm at its wrist singularity"): candidate views at the
# ROI centre's height out to 83 degrees either side of the approach, none farther than 0.7 m from
# the arm's shoulder, the hold scored by the stalk surface each view saw, the search and the hold
# moving at up to 0.3 m/s, the arm's damped inverse from 0.02 (the stepper's 0.04 stalls the camera
# at the wrist singularity, which views from the approach side are near), and the joint-limit roll
# fading continuously above its dead zone.
# unveil vine --config data/config/persistent-arc.yaml
persistent:
  hold_by_area: true
  search_band: true
  search_band_min_azimuth: 0.0
  search_max_angle: 1.45
  search_reach: 0.7
  search_speed: 0.3
  singular_threshold: 0.02
  limit_avoid_soft: true
