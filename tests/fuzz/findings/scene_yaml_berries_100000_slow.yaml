stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}
cluster: {top: [0.003, 0, 1.23], berries: 100000, berry_radius: 0.0001}
