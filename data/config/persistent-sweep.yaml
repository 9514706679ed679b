# persistent-unveil sweeping the level arc around the row (docs/controller.md, "The sweep along
# the arc", "The hold against swaying leaves" and "The arm at a joint limit"): the arc file's settings
# (data/config/persistent-arc.yaml), and instead of the planned search the camera, once on the ROI
# boundary, travels along the arc at the ROI centre's height to its end on the side the arm
# reaches farther (out to 83 degrees, within 0.7 m of the arm's shoulder), until a joint comes
# within 0.1 rad of its limit. The hold then returns to the frame that saw the most stalk
# surface, weighed by the share of the remembered stalk a camera there would see past the
# obstacles of the last 60 frames, and the robot cycle pulls the camera there from the arm's
# current pose (4 /s, unfiltered: a camera whose hold begins late, or that chooses again, is
# at rest by the end). The hold begins 5 s after the first detection (4 s in the arc file): the
# sweep meets more of the arc, and the faster return still ends near the view.
# A held view that the frames at it see covered by a swaying leaf (10 frames in a row with less
# than a fifth of the stalk points it saw) is left for the best candidate 5 cm or more from it.
# With a joint stopped at its position limit the other joints are solved again for the camera's
# twist, the roll about the optical axis given up first ("The arm at a joint limit"). The roll
# that keeps the joints from their limits fades as the camera reaches its held view, and a camera
# parked there stops turning ("The joint-limit roll at a held view").
# unveil vine --config data/config/persistent-sweep.yaml
persistent:
  hold_by_area: true
  search_band: true
  search_band_min_azimuth: 0.0
  search_max_angle: 1.45
  search_reach: 0.7
  search_speed: 0.3
  singular_threshold: 0.02
  limit_avoid_soft: true
  search_sweep: true
  search_sweep_margin: 0.1
  hold_clear: true
  hold_servo: true
  hold_servo_gain: 4.0
  budget_s: 5.0
  hold_sway: true
  limit_resolve: true
  limit_avoid_park: true
