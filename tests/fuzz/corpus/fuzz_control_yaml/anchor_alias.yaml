k: &a 0.5
k_p: *a
roi: &r [1, 2, 3]
