roi_radius: 0.4
