stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}
canes:
  - {p0: [-0.9, 0, 1.29], p1: [0.9, 0, 1.31], radius: 0.015}
cluster: {top: [0.003, 0, 1.23], berries: 5, seed: 2}
wind: {amplitude: 0.1, frequency: 1}
leaves:
  - {base: [0, -0.01, 1.29], stem: [0, -0.07, -0.03], axis: [0, 0, -1], normal: [0, -1, 0], length: 0.12, width: 0.12}
roi_radius: 0.3
approach_start: {eye: [0, -0.9, 1.2], target: [0, 0, 1.2]}
