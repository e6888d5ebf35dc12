# Basins of attraction at a = 1.9, eps = 0.25 (the paper's case 2, docs/model.md: the 0:1,
# 1:1 and 1:3 modes coexist) over initial (barrel speed, ball position), the barrel
# at phi = 0 with the ball at rest and the threshold at 0.
#   phasejax run configs/basins_1p9_0p25.yaml
kind: basins
name: basins_1p9_0p25
model: barrel1
params: {a: 1.9, eps: 0.25}
initial_conditions:
  x: {coordinate: dphi, linspace: [-5.0, 5.0, 120]}   # initial dphi (rad/s): columns
  y: {coordinate: x, linspace: [-0.5, 0.5, 80]}       # initial x (m): rows
  fixed: {phi: 0.0, dx: 0.0, b: 0.0}
mapping:
  t_transient: 10
  window: 50
  max_time: 800
  # RK4 at 0.02 s, half the cost of 0.01 s: the phase error along a cycle does not move
  # what the search reads, its returns, period and <v_b> (docs/performance.md, accuracy)
  solver: {dt: 0.02}
