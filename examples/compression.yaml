# The paper's compression test (seed sections 5-6, Table I): a random periodic sample of
# about 50 fibres (box 1 x 1 x 1, radius 0.015, volume fraction 2%, bending amplitude 90
# degrees, seed 1), friction 0.2, compressed along z by 90%.
#
# Run:   entangle run examples/compression.yaml -o out/compression
# Look:  fibres.pvd, contacts.pvd and box.pvd in ParaView (Tube filter on fibres, radius
#        by the `radius` array); history.csv for the load and contacts per increment.
# Stop:  Ctrl-C or SIGTERM (a checkpoint of the last converged increment is written);
#        go on with  entangle run examples/compression.yaml --restart out/compression
# The test suite runs this case to 0.5% only (tests/CMakeLists.txt). The whole run takes about
# ten minutes on one core: measured in session 12 (other work on the second core at times),
# 30% strain in 36 s, 50% in 3 minutes, 70% in 8, 90% in 10.4 (1719 increments, work balance
# 0.9948, stabilization 1.2% of the work; docs/performance.md, "Session 12").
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
# A softer starting penalty than the default (E r = 150 here), adapted per zone up to what
# keeps penetrations under 5% of the radius, and a longer smooth branch of the penalty law:
# Newton converges in far fewer iterations on this loose sample (docs/theory.md, section 6).
contact: {friction: 0.2, penalty: 1.5, regularization: 0.04}
compression:
  axis: z
  strain: 0.9
  lateral: confined
  increments: 200
  # 0.1 E I / H0^4 here: with the default (1e-3) the soft start of this sample takes steps of
  # about 1e-5 in load factor (docs/theory.md section 6).
  stabilization: 0.1
output: {directory: out/compression, every: 5}
