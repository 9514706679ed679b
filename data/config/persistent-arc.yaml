# persistent-unveil with the search on a level arc around the row (docs/controller.md, "The search
# on a level arc around the row"): candidate views at the ROI centre's height out to 83 degrees
# either side of the approach, none farther than 0.7 m from the arm's shoulder, the hold scored by
# the stalk surface each view saw, and the search and the hold moving at up to 0.3 m/s.
# unveil vine --config data/config/persistent-arc.yaml
persistent:
  hold_by_area: true
  search_band: true
  search_band_min_azimuth: 0.0
  search_max_angle: 1.45
  search_reach: 0.7
  search_speed: 0.3
