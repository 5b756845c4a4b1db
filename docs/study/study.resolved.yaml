name: seed section 6
base:
  material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
  sample:
    box: [1, 1, 1]
    radius: 0.015
    volume_fraction: 0.02
    segment_length: [0.05, 0.15]
    torsion_angle_deg: [0, 360]
    bending_angle_deg: [0, 90]
    seed: 1
    element_length: 3
  contact: {friction: 0.2, penalty: 1.5, regularization: 0.04, point_spacing: 0.5}
  compression: {axis: z, strain: 0.9, lateral: confined, increments: 200, stabilization: 0.05}
  output: {every: 10}
  checkpoint: {every: 20}
crimps_deg: [60, 90, 120]
seeds: [1, 2, 3]
