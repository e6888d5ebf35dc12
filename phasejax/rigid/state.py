"""The reduced state and MuJoCo's, both ways.

Reduced (docs/model.md): y = (φ, φ', x_1, x_1', b_1, …, x_K, x_K', b_K).
MuJoCo: qpos = (X, Z, φ, x_1, …, x_K), qvel = (X', Z', φ', x_1', …, x_K'),
act = (b_1, …, b_K), in the joints' and actuators' own order (looked up by
name, `mjcf.py`).

Into MuJoCo a reduced state goes with the barrel rolling, X = −Rφ and
X' = −Rφ', resting on the ground, Z = `height` (0: just touching) and
Z' = 0. Back, φ is the hinge angle (MuJoCo keeps it unwrapped, as phasejax
does) and X, Z are dropped: with slip or lift-off they are no longer −Rφ and
0, which the trajectory's slip and height records say.
"""

from __future__ import annotations

import mujoco
import numpy as np


def _joint(mj_model, name: str) -> tuple[int, int]:
    index = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if index < 0:
        raise KeyError(f"the MuJoCo model has no joint named {name!r}")
    return int(mj_model.jnt_qposadr[index]), int(mj_model.jnt_dofadr[index])


class StateMap:
    """Indices of the reduced coordinates in qpos, qvel and act of one MuJoCo barrel."""

    def __init__(self, mj_model, n_rods: int, R: float):
        self.n_rods, self.R = n_rods, float(R)
        self.x_pos, self.x_vel = _joint(mj_model, "barrel_x")
        self.z_pos, self.z_vel = _joint(mj_model, "barrel_z")
        self.phi_pos, self.phi_vel = _joint(mj_model, "barrel_phi")
        balls = [_joint(mj_model, f"ball{k}") for k in range(1, n_rods + 1)]
        self.ball_pos = [q for q, _ in balls]
        self.ball_vel = [v for _, v in balls]
        neurons = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"neuron{k}")
                   for k in range(1, n_rods + 1)]
        self.threshold = [int(mj_model.actuator_actadr[i]) for i in neurons]

    @property
    def dim(self) -> int:
        return 2 + 3 * self.n_rods

    def to_mujoco(self, y, data, *, height: float = 0.0) -> None:
        """Write reduced state `y` into `data` (qpos, qvel, act), rolling and on the ground."""
        y = np.asarray(y, dtype=float)
        if y.shape != (self.dim,):
            raise ValueError(f"a state of the {self.n_rods}-rod barrel has {self.dim} numbers, not shape {y.shape}")
        phi, dphi = y[0], y[1]
        data.qpos[self.x_pos], data.qvel[self.x_vel] = -self.R * phi, -self.R * dphi
        data.qpos[self.z_pos], data.qvel[self.z_vel] = height, 0.0
        data.qpos[self.phi_pos], data.qvel[self.phi_vel] = phi, dphi
        for k in range(self.n_rods):
            x, dx, b = y[2 + 3 * k: 5 + 3 * k]
            data.qpos[self.ball_pos[k]], data.qvel[self.ball_vel[k]] = x, dx
            data.act[self.threshold[k]] = b

    def from_mujoco(self, data) -> np.ndarray:
        """The reduced state (φ, φ', x_1, x_1', b_1, …) of `data`."""
        out = [data.qpos[self.phi_pos], data.qvel[self.phi_vel]]
        for k in range(self.n_rods):
            out += [data.qpos[self.ball_pos[k]], data.qvel[self.ball_vel[k]], data.act[self.threshold[k]]]
        return np.array(out, dtype=float)

    def axis(self, data) -> tuple[float, float, float, float]:
        """(X, Z, X', Z'): where the axis is and how it moves (Z from its resting height R)."""
        return (float(data.qpos[self.x_pos]), float(data.qpos[self.z_pos]), float(data.qvel[self.x_vel]),
                float(data.qvel[self.z_vel]))
