# The paper's sample (seed Table I): box 1 x 1 x 1, fibre radius 0.015, volume fraction 2%,
# about 50 fibres, bending amplitude 90 degrees (the middle crimp), seed 1.
#
# Sample run:   entangle generate examples/sample.yaml -o out/sample
#               entangle plot sample out/sample        (writes out/sample/sample.png)
# `entangle run` of this case generates the same sample into its output folder; with no
# load it has nothing to solve (the compression test comes with the compression issue).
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
output: {directory: out/sample}
