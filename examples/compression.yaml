# The paper's compression test (seed sections 5-6, Table I): a random periodic sample of
# about 50 fibres (box 1 x 1 x 1, radius 0.015, volume fraction 2%, bending amplitude 90
# degrees, seed 1), friction 0.2, compressed along z by 90%.
#
# Run:   entangle run examples/compression.yaml -o out/compression
# Look:  fibres.pvd, contacts.pvd and box.pvd in ParaView (Tube filter on fibres, radius
#        by the `radius` array); history.csv for the load and contacts per increment.
# Stop:  Ctrl-C or SIGTERM (a checkpoint of the last converged increment is written);
#        go on with  entangle run examples/compression.yaml --restart out/compression
# The test suite runs this case to 0.5% only (tests/CMakeLists.txt). This is the study's sample
# crimp90_seed1 (a test checks that they are the same case). Its whole run to 90%, one thread,
# with the defaults of session 38: 266 increments, 4 334 Newton iterations, work balance 1.0048
# at 90%, stabilization 0.73% of the work, 68 to 72 s in the study with another sample beside it
# (with session 35's stabilization of 0.1: 299, 4 416, 0.9993, 1.27%). How that time went down
# from 12 minutes (session 17), and what each change did to this sample's path:
# docs/performance.md, sections "Session 17" to "Session 38".
# The same case in SI units: examples/compression_si.yaml.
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
# Contact points every half radius along a zone (the default is one radius): the contact
# elements built again at each increment change the contact energy less, and the work
# balance of the study's nine samples at 90% holds closer (docs/performance.md, "Session 15").
# Off here as by default, `contact.max_slide: 0.5` cuts back the increments whose fibres slid
# half a radius past their contact elements: the study's 60- and 90-degree samples then balance
# within 0.6% at 90%, the 120-degree ones 1.2 to 3.4% above, in a third more time
# (docs/performance.md, "Session 26"; `entangle analyze` shows where a run's balance goes).
contact: {friction: 0.2, penalty: 1.5, regularization: 0.04, point_spacing: 0.5}
compression:
  axis: z
  strain: 0.9
  lateral: confined
  increments: 200
  # 0.05 E I / H0^4 here (the study's since session 38; 0.1 before): with the case default
  # (1e-3) the soft start of this sample takes steps of about 1e-5 in load factor (docs/theory.md
  # section 6). At 0.1 the viscous term took 1.27% of the work to 90%, at 0.05 0.73%.
  stabilization: 0.05
output: {directory: out/compression, every: 5}
