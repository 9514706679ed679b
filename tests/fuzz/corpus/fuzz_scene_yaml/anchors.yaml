stalk: &s {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}
canes: [*s, *s]
wires: [*s]
