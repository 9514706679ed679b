# Parameters of `unveil velocity` for data/canned/stalk_behind_leaf.pcd: the paper's experimental
# values (Section VI) and the ROI centre, in the camera frame, 0.05 m behind the stalk.
roi: [0.0, 0.0, 0.5]
roi_radius: 0.4
d_c: 0.001
d_0: 0.01
k: 0.05
k_p: 5
k_o: 5
