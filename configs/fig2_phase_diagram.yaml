# The paper's phase diagram (docs/model.md, "Modes") at publication resolution:
# 50 x 50 cells of (a, eps) x 64 random initial conditions (+ up to 8 seeded from
# the neighbouring cells of the previous row), the Hopf line of model A on top.
#   phasejax run configs/fig2_phase_diagram.yaml
kind: phase_diagram
name: fig2_phase_diagram
model: barrel1
grid:
  a: {linspace: [1.0, 2.6, 50]}
  eps: {logspace: [0.01, 1.5, 50]}
initial_conditions:
  count: 64
  seed: 0
  # the default box's |dphi| <= 4 rad/s misses the 1:1 mode at eps >~ 0.9, which rolls
  # at ~6 rad/s before its fold at eps = 0.975 (found by continuation, docs/cycles.md)
  box: {dphi: [-7.0, 7.0]}
  seed_from_neighbours: 8
mapping:
  t_transient: 10
  window: 50
  max_time: 800
  # RK4 at 0.02 s, half the cost of 0.01 s: the phase error along a cycle does not move
  # what the search reads, its returns, period and <v_b> (docs/performance.md, accuracy)
  solver: {dt: 0.02}
# borders of the n_r regions by continuation (docs/jobs.md, "Borders"), compared with the map cell by cell
borders:
  modes: auto
  max_branches: 13   # 2149 of 2199 calm cells agree; 12: 2057, 16: 1852 (docs/jobs.md, "Borders")
  curve_steps: 60
