# A coarse phase diagram of the one-rod barrel: the README's main-job command.
#   phasejax run configs/quick.yaml
# 20 x 20 cells x 48 random initial conditions (+ up to 8 seeded from neighbours);
# about 2.5 min on 2 cores with an empty compilation cache (docs/performance.md).
# Writes results/quick/quick.zarr and the figures.
kind: phase_diagram
name: quick
model: barrel1
grid:
  a: {linspace: [1.0, 2.6, 20]}        # neuron gain (1/m): rows
  eps: {logspace: [0.01, 1.5, 20]}     # adaption rate (m²/s): columns, log-spaced
initial_conditions:
  count: 48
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
# borders of the n_r regions by continuation of the special points of each 1:M mode's branch
# (docs/jobs.md, "Borders"), compared with the certified map cell by cell
borders:
  modes: auto
  max_branches: 3
  curve_steps: 40
