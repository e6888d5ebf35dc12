# A small phase diagram of a model that is not a barrel: the driven pendulum of
# examples/pendulum.py (docs/models.md). From the repository root:
#   phasejax run configs/pendulum_quick.yaml
# 2 x 7 cells x 32 initial conditions; the 1:1 rotation locked to the drive
# (a Shapiro step) exists only inside a band of constant torque.
kind: phase_diagram
name: pendulum_quick
model: examples/pendulum.py:DrivenPendulum
grid:
  forcing: {values: [0.15, 0.3]}       # periodic torque A: rows
  torque: {linspace: [0.7, 1.0, 7]}    # constant torque F: columns
initial_conditions:
  count: 32
  seed: 0
mapping:
  t_transient: 10
  window: 50
  max_time: 600
