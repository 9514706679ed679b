stalk: {p0: [.nan, 0, 1], p1: [0, .inf, 1], radius: 0.004}
