# Large-deflection cantilever (VALIDATION.md B1): a straight fibre clamped at one end, a dead
# tip force perpendicular to it. lambda = P L^2 / (E I) = 5: the tip rotates by 1.215 rad
# and moves by w/L = 0.714 sideways, u/L = 0.388 back (Mattiasson 1981). With 80 linear
# elements the tip agrees to 3e-4 (40 give 1.1e-3: the element converges at second order).
#
# Sample run:   entangle run examples/cantilever.yaml -o out/cantilever
# Then open out/cantilever/fibres.pvd in ParaView (Tube filter, vary radius by `radius`).
material: {young_modulus: 1.0e4, poisson_ratio: 0.0}
fibres:
  radius: 0.001
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
      elements: 80
boundary:
  - {fibre: 0, end: start, fix: all}
  # P = 5 E I / L^2 with I = pi r^4 / 4: 5 * 1e4 * 7.853981634e-13
  - {fibre: 0, end: end, force: [0, -3.926990817e-8, 0]}
loading: {increments: 20}
output: {directory: out/cantilever, every: 1}
