# The small phase diagram whose result is stored in tests/snapshots/ and compared
# in CI (tests/test_snapshot.py). Regenerate deliberately with
#   python scripts/update_snapshot.py
kind: phase_diagram
name: ci_snapshot
model: barrel1
grid:
  a: {values: [1.4, 1.9, 2.4]}
  eps: {values: [0.05, 0.25, 0.8]}
initial_conditions:
  count: 24
  seed: 0
  # the default box's |dphi| <= 4 rad/s misses the 1:1 mode at eps >~ 0.9, which rolls
  # at ~6 rad/s before its fold at eps = 0.975 (found by continuation, docs/cycles.md)
  box: {dphi: [-7.0, 7.0]}
  seed_from_neighbours: 4
mapping:
  t_transient: 10
  window: 50
  max_time: 600
  # RK4 at 0.02 s, half the cost of 0.01 s: the phase error along a cycle does not move
  # what the search reads, its returns, period and <v_b> (docs/performance.md, accuracy)
  solver: {dt: 0.02}
hopf_line: false
output:
  figures: false
