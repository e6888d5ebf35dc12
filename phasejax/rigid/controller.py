"""The neuron and the damped-spring actuator, coupled into MuJoCo's dynamics.

Per rod k, from the ball's position x_k and speed x_k' (MuJoCo's qpos, qvel)
and the threshold b_k (the activation of actuator `neuron{k}`):

    y_k   = σ(a (x_k − b_k))
    b_k'  = ε a (2 y_k − 1)                                      → ctrl of neuron{k} (act' = ctrl)
    x_t   = 2R (y_k − ½),   x_t' = 2R a y_k (1 − y_k) (x_k' − b_k')
    F_k   = −m Ω² (x_k − x_t) − m Γ (x_k' − x_t')                → ctrl of drive{k} (force = ctrl)

exactly the formulas of `phasejax.models.barrel.neuron` (the tests hold MuJoCo's
accelerations and act' to the reduced vector field's), written with `math` on
Python floats rather than jax: MuJoCo calls this at each of RK4's four stages,
a few microseconds each.

MuJoCo has one control callback per process (`mjcb_control`); `installed`
sets it for the duration of a block and restores the one before.
"""

from __future__ import annotations

import contextlib
import math

import mujoco

_JOINT = mujoco.mjtObj.mjOBJ_JOINT
_ACT = mujoco.mjtObj.mjOBJ_ACTUATOR


def sigmoid(z: float) -> float:
    """σ(z) = 1 / (1 + e^{−z}), without overflow for large |z|."""
    if z >= 0.0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)


def neuron_and_force(x: float, dx: float, b: float, a: float, eps: float, R: float, m: float, omega2: float,
                     gamma: float) -> tuple[float, float]:
    """(b', F_act) of one rod (module docstring)."""
    y = sigmoid(a * (x - b))
    db = eps * a * (2.0 * y - 1.0)
    target = 2.0 * R * (y - 0.5)
    target_rate = 2.0 * R * a * y * (1.0 - y) * (dx - db)
    return db, -m * omega2 * (x - target) - m * gamma * (dx - target_rate)


class Controller:
    """Sets ctrl (the forces and the thresholds' rates) from the state of `data`'s balls.

    `drive=False` leaves the balls free on their rods (F_k = 0; the thresholds still adapt)."""

    def __init__(self, mj_model, params: dict[str, float], n_rods: int, *, drive: bool = True):
        self.qpos = [int(mj_model.jnt_qposadr[_id(mj_model, _JOINT, f"ball{k}")]) for k in range(1, n_rods + 1)]
        self.qvel = [int(mj_model.jnt_dofadr[_id(mj_model, _JOINT, f"ball{k}")]) for k in range(1, n_rods + 1)]
        self.drive = [_id(mj_model, _ACT, f"drive{k}") for k in range(1, n_rods + 1)]
        self.neuron = [_id(mj_model, _ACT, f"neuron{k}") for k in range(1, n_rods + 1)]
        self.act = [int(mj_model.actuator_actadr[i]) for i in self.neuron]
        self.constants = tuple(params[n] for n in ("a", "eps", "R", "m", "omega2", "gamma"))
        self.drives = drive
        self.rods = tuple(zip(self.qpos, self.qvel, self.act, self.drive, self.neuron))

    def __call__(self, mj_model, data) -> None:
        # .item() hands Python floats to the arithmetic, not numpy scalars (slower per operation):
        # this runs four times a step
        qpos, qvel, act, ctrl = data.qpos.item, data.qvel.item, data.act.item, data.ctrl
        for i_x, i_v, i_b, i_drive, i_neuron in self.rods:
            db, force = neuron_and_force(qpos(i_x), qvel(i_v), act(i_b), *self.constants)
            ctrl[i_neuron] = db
            ctrl[i_drive] = force if self.drives else 0.0


def _id(mj_model, kind, name: str) -> int:
    index = mujoco.mj_name2id(mj_model, kind, name)
    if index < 0:
        raise KeyError(f"the MuJoCo model has no {kind.name} named {name!r}")
    return index


@contextlib.contextmanager
def installed(controller):
    """MuJoCo's control callback set to `controller` inside the block."""
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(controller)
    try:
        yield controller
    finally:
        mujoco.set_mjcb_control(previous)
