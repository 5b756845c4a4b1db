# Two fibres crossing at right angles (VALIDATION.md C3), both clamped at their ends; the
# clamps of the upper one move down by 0.03, pressing it onto the lower one. The contact
# force balances the clamps' reactions; the adaptive penalty keeps the penetration under 5%
# of the radius.
#
# Sample run:   entangle run examples/crossed_fibres.yaml -o out/crossed
# ParaView: out/crossed/fibres.pvd (Tube filter on `radius`) and out/crossed/contacts.pvd
# (Glyph filter, arrows oriented by `normal_force`).
material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
fibres:
  radius: 0.01
  list:
    - points: [[-0.5, 0, 0], [0.5, 0, 0]]
      elements: 40
    - points: [[0, -0.5, 0.0201], [0, 0.5, 0.0201]]
      elements: 40
boundary:
  - {fibre: 0, end: start, fix: all}
  - {fibre: 0, end: end, fix: all}
  - {fibre: 1, end: start, fix: all, displacement: [0, 0, -0.03]}
  - {fibre: 1, end: end, fix: all, displacement: [0, 0, -0.03]}
contact:
  friction: 0.2
  max_penetration: 0.05
loading: {increments: 10}
output: {directory: out/crossed, every: 1}
