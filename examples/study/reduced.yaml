# A reduced study: two small samples (box 0.5, bending amplitudes 60 and 90 degrees, seed 3)
# compressed by 5%: a few seconds. The test suite runs such a study (tests/cli/test_cli.cpp).
#
# Run:   entangle study examples/study/reduced.yaml -o out/reduced
# Look:  out/reduced/analysis/report.html; each sample's run in out/reduced/samples/NAME/
name: reduced
base:
  material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
  sample: {box: [0.5, 0.5, 0.5], radius: 0.015, volume_fraction: 0.02}
  contact: {friction: 0.2}
  compression: {axis: z, strain: 0.05, increments: 5}
crimps_deg: [60, 90]
seeds: [3]
