k: .nan
d_0: .inf
