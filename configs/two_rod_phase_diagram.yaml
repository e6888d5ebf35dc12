# Beyond the paper: the phase diagram of the two-rod barrel (rods at right angles,
# docs/model.md) in the (a, eps) plane, coloured by n_r, the number of coexisting
# stable rolling limit cycles (docs/jobs.md, "The two-rod barrel's phase diagram").
#   phasejax run configs/two_rod_phase_diagram.yaml
# 16 x 16 cells x 32 random initial conditions (+ up to 8 seeded from neighbours).
kind: phase_diagram
name: two_rod_phase_diagram
model: barrel2
grid:
  a: {linspace: [1.0, 2.6, 16]}
  eps: {logspace: [0.02, 1.6, 16]}
initial_conditions:
  count: 32
  seed: 0
  # the 1:1 mode rolls at 5.8-6.7 rad/s for eps = 1.0-1.5 (docs/modes.md)
  box: {dphi: [-7.0, 7.0]}
  seed_from_neighbours: 8
mapping:
  t_transient: 10
  # slow 1:1 rolling at low a and eps has periods of 15-20 s (17.3 s at a = 1.2,
  # eps = 0.05): a 50 s window holds too few of them and left those cells unresolved
  window: 100
  # the slow and fast tori never settle and run to max_time: 800 s (half the
  # catalogue's default) keeps them affordable
  max_time: 800
  solver: {dt: 0.02}
