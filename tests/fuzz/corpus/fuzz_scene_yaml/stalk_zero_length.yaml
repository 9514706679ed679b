stalk: {p0: [0, 0, 1], p1: [0, 0, 1], radius: 0.004}
