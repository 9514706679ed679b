d_c: 0.001
d_0: 0.01
k: 0.05
k_p: 5
k_o: 5
roi_radius: 0.4
r_hat_min: 1e-4
lever_min: 1e-3
roi: [0, 0, 0.5]
