# unveil mock vine scene: world frame, z up, metres, colours 0-255.
# canes / wires / stalk: capped cylinders p0 -> p1. The stalk is the object of interest (label 1).
# cluster: berries packed (seeded) in a cone from top along axis; ROI centre = berry centroid.
# leaves: stem (petiole) from base to base+stem, then a blade of length x width along axis,
#   normal (orthogonalised to axis), curvature [1/m], lobe depth, wind phase [rad].
# wind: sway amplitude [rad] and frequency [Hz]; approach_start: camera eye/target (or pose).
roi_radius: 0.4
canes:
  - {p0: [-0.9, 0, 1.29], p1: [0.9, 0, 1.31], radius: 0.015, color: [105, 72, 44]}
wires:
  - {p0: [-1.2, -0.022, 1.2685], p1: [1.2, -0.022, 1.2925], radius: 0.0015, color: [158, 160, 166]}
  - {p0: [-1.2, 0.02, 1.5385], p1: [1.2, 0.02, 1.5625], radius: 0.0015, color: [158, 160, 166]}
stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004, color: [200, 28, 32]}
cluster: {top: [0.003, 0, 1.2301], axis: [0.03, 0, -1], length: 0.14, top_radius: 0.05, berry_radius: 0.009, berries: 60, seed: 7, color: [72, 30, 88]}
wind: {amplitude: 0.08, frequency: 0.5}
approach_start: {eye: [0.0618, -0.948, 1.2124]}
leaves:
  - {base: [-0.0104, -0.0105, 1.2894], stem: [0.0122, -0.0752, -0.0299], axis: [-0.2828, -0.0151, -0.9591], normal: [-0.117, -0.9919, 0.0501],
     length: 0.1298, width: 0.1348, curvature: 1.87, lobe: 0.15, stem_radius: 0.0015, color: [77, 116, 28], phase: 1.735}
  - {base: [-0.05, -0.0105, 1.2889], stem: [-0.0131, -0.1423, 0.0585], axis: [-0.3063, 0.2762, -0.911], normal: [0.1822, -0.9223, -0.3409],
     length: 0.1551, width: 0.1677, curvature: -0.83, lobe: 0.21, stem_radius: 0.0015, color: [68, 135, 38], phase: 4.523}
  - {base: [0.2208, -0.002, 1.3173], stem: [0.0269, 0.0467, 0.0104], axis: [0.6304, 0.5962, -0.497], normal: [-0.3429, 0.7884, 0.5108],
     length: 0.1146, width: 0.1039, curvature: 0.32, lobe: 0.2, stem_radius: 0.0015, color: [51, 132, 45], phase: 3.783}
  - {base: [-0.3038, 0.0147, 1.2997], stem: [0.0237, -0.058, 0.056], axis: [0.4364, -0.353, -0.8277], normal: [0.0226, -0.9153, 0.4022],
     length: 0.1347, width: 0.1227, curvature: 3.83, lobe: 0.23, stem_radius: 0.0015, color: [76, 145, 44], phase: 4.811}
  - {base: [-0.5023, 0.0066, 1.3079], stem: [-0.0021, -0.0425, -0.0297], axis: [-0.2074, -0.3497, -0.9136], normal: [0.0507, -0.9365, 0.3469],
     length: 0.158, width: 0.1584, curvature: 0, lobe: 0.22, stem_radius: 0.0015, color: [64, 126, 37], phase: 4.586}
  - {base: [0.2799, -0.0082, 1.3157], stem: [-0.008, -0.037, 0.0173], axis: [-0.03, -0.4903, -0.8711], normal: [-0.1177, -0.8637, 0.4902],
     length: 0.153, width: 0.1418, curvature: 0.43, lobe: 0.24, stem_radius: 0.0015, color: [76, 129, 44], phase: 3.725}
  - {base: [-0.4289, -0.0056, 1.3092], stem: [-0.0197, -0.0523, -0.031], axis: [-0.3811, -0.0024, -0.9245], normal: [0.0469, -0.9988, -0.0167],
     length: 0.1434, width: 0.1366, curvature: 1.26, lobe: 0.19, stem_radius: 0.0015, color: [64, 107, 43], phase: 1.965}
  - {base: [0.2498, -0.0149, 1.3048], stem: [-0.0172, -0.0503, 0.0313], axis: [-0.8714, -0.4489, 0.1978], normal: [0.3055, -0.8122, -0.4971],
     length: 0.144, width: 0.131, curvature: -2.45, lobe: 0.21, stem_radius: 0.0015, color: [45, 129, 26], phase: 5.967}
  - {base: [0.2886, -0.0071, 1.29], stem: [-0.0236, -0.0419, -0.0517], axis: [-0.4982, -0.0109, -0.867], normal: [0.6635, -0.6484, -0.3732],
     length: 0.1122, width: 0.125, curvature: -0.89, lobe: 0.21, stem_radius: 0.0015, color: [65, 109, 30], phase: 5.196}
  - {base: [0.403, 0.0049, 1.3187], stem: [0.007, 0.0995, -0.0035], axis: [0.1831, 0.2125, -0.9598], normal: [-0.1677, 0.9688, 0.1825],
     length: 0.1191, width: 0.1203, curvature: -0.11, lobe: 0.28, stem_radius: 0.0015, color: [72, 125, 52], phase: 0.248}
  - {base: [-0.1963, -3e-04, 1.3128], stem: [0.0053, 0.0358, -0.024], axis: [-0.4033, -0.1491, -0.9028], normal: [0.5478, 0.751, -0.3687],
     length: 0.1107, width: 0.1047, curvature: 2.24, lobe: 0.29, stem_radius: 0.0015, color: [47, 143, 26], phase: 1.76}
  - {base: [0.4102, 0.0118, 1.3138], stem: [-0.0448, 0.0686, 0.046], axis: [-0.1332, -0.0101, -0.991], normal: [-0.0963, 0.9954, 0.0028],
     length: 0.1192, width: 0.1243, curvature: -1.1, lobe: 0.23, stem_radius: 0.0015, color: [58, 133, 45], phase: 1.336}
  - {base: [-0.4611, 0.0034, 1.2803], stem: [1e-04, 0.0607, -0.0028], axis: [0.7655, 0.1428, -0.6274], normal: [-0.5414, 0.67, -0.5079],
     length: 0.1621, width: 0.1847, curvature: -1.76, lobe: 0.24, stem_radius: 0.0015, color: [64, 143, 50], phase: 0.325}
  - {base: [0.4445, -0.0069, 1.2916], stem: [0.0274, -0.0634, 0.0152], axis: [0.3871, -0.0638, -0.9198], normal: [0.3264, -0.9235, 0.2014],
     length: 0.1179, width: 0.1102, curvature: 3, lobe: 0.22, stem_radius: 0.0015, color: [74, 145, 26], phase: 3.024}
  - {base: [-0.3529, 0.0089, 1.284], stem: [-0.0338, 0.088, -0.0037], axis: [-0.4525, 0.45, -0.7699], normal: [0.5285, 0.8307, 0.175],
     length: 0.1081, width: 0.1003, curvature: 1.1, lobe: 0.26, stem_radius: 0.0015, color: [76, 117, 45], phase: 2.372}
  - {base: [-0.4228, 0.0122, 1.304], stem: [-0.0053, 0.0482, 0.0252], axis: [-0.0087, 0.4178, -0.9085], normal: [-0.3689, 0.8431, 0.3913],
     length: 0.1462, width: 0.1356, curvature: -1.02, lobe: 0.13, stem_radius: 0.0015, color: [50, 143, 38], phase: 3.627}
  - {base: [-0.3219, -0.0096, 1.308], stem: [0.0023, 0.036, 0.0586], axis: [0.5327, 0.6907, -0.4891], normal: [-0.3368, 0.7032, 0.6261],
     length: 0.1392, width: 0.1528, curvature: 3.13, lobe: 0.12, stem_radius: 0.0015, color: [58, 124, 44], phase: 5.119}
  - {base: [-0.0831, 0.0044, 1.3134], stem: [0.0178, -0.052, 0.0726], axis: [-0.8067, -0.2846, 0.5178], normal: [0.3012, -0.952, -0.054],
     length: 0.146, width: 0.14, curvature: 2.47, lobe: 0.22, stem_radius: 0.0015, color: [46, 148, 38], phase: 4.873}
