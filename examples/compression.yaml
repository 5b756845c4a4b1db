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
# crimp90_seed1 (a test checks that they are the same case). Its whole run, in session 17 on a
# machine about half as fast as session 12's, one thread, nothing else running, with the
# defaults of session 17 (`direct`, `loading.steady_rule: mean`): 90% in 12 minutes (730 s,
# 1965 increments, work balance 1.0031, stabilization 1.2% of the work; docs/performance.md,
# "Whole-run benchmark"); on session 18's machine (1.7 times as fast) 431 s, and 264 s with the
# faster option `--set loading.line_search=true --set compression.max_energy_loss=5e-3` (the
# line search from the start, an energy check on its long steps: balance 0.9976 at 90%, within
# 1.6% along the path; docs/theory.md section 6, "Energy check"). Since the zone rule of
# session 19 (4622bce) its default path is another: 2069 increments, 14 443 Newton iterations,
# balance 1.0039, stabilization 1.24%, 471 s in the study with another sample beside it; since
# session 21 (the stall rule, loading.stall_iterations: 4 in compression tests) 2039
# increments, 14 072 Newton iterations, balance 1.0059, stabilization 1.25%, 363 s alone on one
# thread (docs/performance.md, "Session 21"); since session 22 (the step back to the one cut
# back, loading.step_recovery: 1 in compression tests) 1119 increments, 10 116 Newton
# iterations, balance 0.9987, stabilization 1.18%, 297 s in the study with another sample
# beside it (docs/performance.md, "Session 22"); since session 23 (the beam kernel's seven-point
# section rule, another round-off) 1197 increments, 10 556 Newton iterations, balance 0.9853,
# stabilization 1.18%, 269.6 s alone on one thread (290.7 s for session 22's path measured the
# same way; docs/performance.md, "Session 23"); since session 25 (UMFPACK's symmetric strategy,
# the contact kernel on nodal weights, the beam kernel's reference part once) 999 increments,
# 9 475 Newton iterations, balance 0.9922, stabilization 1.15%, 170.4 s alone on one thread,
# 159.7 s on two (docs/performance.md, "Session 25"); since session 27 (the line search from the
# first increment and the energy check at 1e-2, the compression test's defaults) 367 increments,
# 7 111 Newton iterations, balance 0.9931, stabilization 1.36%, 145.2 s on one thread beside
# another run, against 173.8 s for the path of before (docs/performance.md, "Session 27"). In session 16, with two to four runs sharing the cores and the step
# rule `in_a_row`: 26 minutes (2179 increments, balance 1.0008, stabilization 1.3%); at 30%
# strain after 2 minutes, 50% after 7, 70% after 20. With `symmetric_part` (session 15's study) it took
# 42 minutes (2124 increments, balance 1.0108); with contact points every radius (session 12's
# study) 13 minutes on session 12's machine (2101 increments, balance 1.0091).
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
  # 0.1 E I / H0^4 here: with the default (1e-3) the soft start of this sample takes steps of
  # about 1e-5 in load factor (docs/theory.md section 6).
  stabilization: 0.1
output: {directory: out/compression, every: 5}
