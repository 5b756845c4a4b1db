# entangle 0.1.0: the case as run, every default filled in
material:
  young_modulus: 10000
  poisson_ratio: 0.3
sample:
  box: [1, 1, 1]
  radius: 0.015
  volume_fraction: 0.02
  segment_length: [0.05, 0.15]
  torsion_angle_deg: [0, 360]
  bending_angle_deg: [0, 120]
  seed: 1
  clearance: 0.1
  min_curvature_radius: 1
  min_fibre_length: 3
  max_attempts: 30
  element_length: 3
  near_distance: 1
boundary:
  []
loading:
  increments: 200
  min_step: 1e-06
  max_iterations: 25
  stall_iterations: 4
  residual_tolerance: 1e-06
  energy_tolerance: 1e-16
  line_search: true
  line_search_on_failure: true
  line_search_step: 1e-05
  keep_line_search: true
  last_resort_iterations: 100
  easy_iterations: 4
  growth: 1.5
  steady_increments: 10
  steady_iterations: 8
  steady_rule: mean
  step_recovery: 1
  linear_solver: auto
  lu: mumps
  direct_memory_limit: 8
  direct_operations_limit: 10000
  linear_forcing: 0
  rebuild_near: 0.01
output:
  directory: .
  every: 10
checkpoint:
  every: 20
  keep: 2
compression:
  axis: z
  strain: 0.9
  lateral: confined
  stabilization: 0.05
  max_energy_loss: 0.01
  energy_check_min_step: 1e-05
contact:
  enabled: true
  friction: 0.2
  max_penetration: 0.05
  penalty: 1.5
  regularization: 0.04
  reversible_slip: 0.01
  adapt_penalty: true
  max_penalty_raise: 100
  follow_slip: 0.1
  ceiling_keep_slide: 0.05
  max_slide: 0
  predict_elements: false
  proximity: 1
  point_spacing: 0.5
  min_points: 3
  self_exclusion: 8
  parallel_angle_deg: 15
  crossing_angle_deg: 30
  closest_tolerance: 0.05
  crossing_patch: 0
  lateral_reach: 0
  follow_normal: false
