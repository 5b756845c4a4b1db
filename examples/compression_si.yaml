# The paper's compression test (examples/compression.yaml) in SI units: metres, pascals,
# newtons. Every length is the paper's times 1e-3 (fibres of radius 15 um in a 1 mm box) and
# the modulus is the paper's 1e4 times 1e5; the contact penalty, a force per length of fibre
# per length of penetration, scales as E times a length: 1.5 times 1e2. The stabilization
# (in E I / H0^4) and the contact lengths (in radii) need no change. The run is the paper's
# sample's, its stress in pascals (1e5 times the paper's units' stress), its force in newtons
# (1e-1 times). Both compressed to 50% (`--set compression.strain=0.5`; measured in session 30,
# with the stabilization of 0.1 both had then): the first 37
# increments' stress / E agree to 3e-9, then the paths part as any two runs with other
# round-off do (docs/performance.md, "Session 30"); 46.9 s against 37.3 s in the paper's units
# (one thread each, other runs beside them); before session 30 the LU's pivoting made the SI
# run 279 s.
#
# Run:   entangle run examples/compression_si.yaml -o out/compression_si
material: {young_modulus: 1.0e9, poisson_ratio: 0.3}
sample:
  box: [1.0e-3, 1.0e-3, 1.0e-3]
  radius: 1.5e-5
  volume_fraction: 0.02
  segment_length: [5.0e-5, 1.5e-4]
  torsion_angle_deg: [0, 360]
  bending_angle_deg: [0, 90]
  seed: 1
  element_length: 3
contact: {friction: 0.2, penalty: 150, regularization: 0.04, point_spacing: 0.5}
compression:
  axis: z
  strain: 0.9
  lateral: confined
  increments: 200
  stabilization: 0.05
output: {directory: out/compression_si, every: 5}
