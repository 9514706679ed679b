stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}
approach_start: {pose: [0, 0, 0, 0, 0, 0], eye: [0, -1, 1]}
