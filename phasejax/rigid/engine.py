"""One barrel in MuJoCo: the compiled model, its state in reduced coordinates,
and a trajectory with what it measured.

`RigidBarrel(model, params, options)` builds the MJCF of `mjcf.py`, compiles
it and holds one `mujoco.MjData`. `run(y0, t1, window=…)` starts from the
reduced state y0 (rolling, on the ground: `state.py`), takes t1 / timestep
MuJoCo steps with the neuron and actuator of `controller.py` in MuJoCo's
control callback, and returns a `RigidResult`: the reduced states sampled on
[t1 − window, t1] and, from every step, the slip, the depth of the contact,
the time in the air and at the rods' end stops.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time

import mujoco
import numpy as np

from ..errors import ParameterError
from . import controller as _controller
from . import observe
from .mjcf import ball_stop, barrel_mjcf, resting_depth, rod_angles, scalar_params
from .options import RigidOptions
from .state import StateMap

#: how many steps apart the state is checked for MuJoCo's instability warnings and non-finite values
CHECK_EVERY = 100


@dataclasses.dataclass
class SlipRecord:
    """|v_c| over the steps in contact: its maximum, its mean, and the steps it was taken over."""

    max: float = 0.0
    total: float = 0.0
    steps: int = 0

    def copy(self) -> "SlipRecord":
        return dataclasses.replace(self)

    def add(self, speed: float) -> None:
        self.max = max(self.max, speed)
        self.total += speed
        self.steps += 1

    @property
    def mean(self) -> float | None:
        return self.total / self.steps if self.steps else None


@dataclasses.dataclass
class RigidResult:
    """A MuJoCo trajectory in the reduced coordinates, with the contact's records.

    `window_t`, `window` (n, dim): the samples on [t1 − window, t1]; `axis_window` (n, 2):
    where the axis was then, (X, Z) (Z: its height above R). `slip` covers every step, `slip_window` the steps of the
    window. `status` is "ok", or "non_finite" where MuJoCo reported an unstable or
    non-finite state: the trajectory stops there, and `t_final` and the records are
    those of the last check before (every `CHECK_EVERY` steps) that found it sound.
    `warnings` holds MuJoCo's warnings of the run, word for word."""

    window_t: np.ndarray
    window: np.ndarray
    axis_window: np.ndarray
    final_state: np.ndarray
    t_final: float
    status: str
    slip: SlipRecord
    slip_window: SlipRecord
    max_penetration: float
    airborne_time: float
    end_stop_time: float
    steps: int
    wall_time: float
    warnings: list[str] = dataclasses.field(default_factory=list)

    def mean_velocity(self, R: float) -> float | None:
        """⟨v_b⟩ = R (φ(end) − φ(start)) / duration over the window, as `phasejax simulate`."""
        duration = self.window_t[-1] - self.window_t[0] if len(self.window_t) > 1 else 0.0
        if self.status != "ok" or duration <= 0:
            return None
        return float(R * (self.window[-1, 0] - self.window[0, 0]) / duration)

    def mean_axis_velocity(self) -> float | None:
        """−(X(end) − X(start)) / duration: how fast the axis really went (−Rφ' without slip)."""
        duration = self.window_t[-1] - self.window_t[0] if len(self.window_t) > 1 else 0.0
        if self.status != "ok" or duration <= 0:
            return None
        return float(-(self.axis_window[-1, 0] - self.axis_window[0, 0]) / duration)


class RigidBarrel:
    """A `Barrel` of phasejax.models with `params` (scalars), built in MuJoCo."""

    def __init__(self, model, params, options: RigidOptions = RigidOptions(), *, drive: bool = True):
        self.model, self.options = model, options.validate()
        self.params = scalar_params(params.validate())
        self.n_rods = len(rod_angles(model))
        self.xml = barrel_mjcf(model, params, self.options)
        self.mj_model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.mj_model)
        self.map = StateMap(self.mj_model, self.n_rods, self.params["R"])
        self.controller = _controller.Controller(self.mj_model, self.params, self.n_rods, drive=drive)

    @property
    def dim(self) -> int:
        return self.map.dim

    def set_state(self, y, *, height: float | None = None) -> None:
        """Start from reduced state y at t = 0: rolling without slip, the axis at height R + `height`
        (by default sunk into the ground as deep as the soft contact holds it at rest, `resting_depth`)."""
        if height is None:
            height = -resting_depth(self.options, self.params["g"])
        mujoco.mj_resetData(self.mj_model, self.data)
        self.map.to_mujoco(y, self.data, height=height)
        with _controller.installed(self.controller):
            mujoco.mj_forward(self.mj_model, self.data)

    def state(self) -> np.ndarray:
        """The current state in reduced coordinates."""
        return self.map.from_mujoco(self.data)

    def energy(self) -> float:
        """Kinetic + gravitational (MuJoCo's) + the actuator's potential (`observe.py`; none
        when the balls are not driven)."""
        with _controller.installed(self.controller):
            kinetic, potential = observe.mechanical_energy(self.mj_model, self.data)
        if not self.controller.drives:
            return kinetic + potential
        return kinetic + potential + observe.actuator_potential(self.state(), self.params, self.n_rods)

    def slip(self) -> float | None:
        """The contact point's velocity relative to the ground now (None in the air)."""
        return observe.contact_point_velocity(self.data, self.map)

    def run(self, y0, t1: float, *, window: float | None = None, save_dt: float = 0.05) -> RigidResult:
        """Integrate from y0 to t1 (s), sampling the reduced state every `save_dt` on
        [t1 − window, t1] (the whole run if `window` is None). t1, window and save_dt are
        rounded to whole MuJoCo steps."""
        dt = self.options.timestep
        window = t1 if window is None else window
        for name, value in (("t1", t1), ("window", window), ("save_dt", save_dt)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "finite and > 0")
        if window > t1:
            raise ParameterError("window", window, f"<= t1 = {t1:g}")
        y0 = np.asarray(y0, dtype=float)
        if y0.shape != (self.dim,) or not np.all(np.isfinite(y0)):
            raise ParameterError("y0", y0.tolist(), f"{self.dim} finite numbers ({', '.join(self.model.state_names)})")
        n_steps = max(1, round(t1 / dt))
        every = max(1, round(save_dt / dt))
        first = n_steps - (round(window / dt) // every) * every  # the first sampled step

        self.set_state(y0)
        data, m, smap = self.data, self.mj_model, self.map
        slip, slip_window = SlipRecord(), SlipRecord()
        times, states, axis = [], [], []

        def sample():
            times.append(data.time)
            states.append(smap.from_mujoco(data))
            axis.append(smap.axis(data)[:2])

        max_depth = airborne = at_stop = 0.0
        status, warnings = "ok", _instability_count(data)
        balls, stop = smap.ball_pos, ball_stop(self.params, self.options)
        # checked: the last step at which the state was found sound; sound: the records then
        step, checked = 0, 0
        sound = (slip.copy(), slip_window.copy(), max_depth, airborne, at_stop)
        start = time.perf_counter()
        with _controller.installed(self.controller), _collected_warnings() as messages:
            if first == 0:
                sample()
            for step in range(1, n_steps + 1):
                mujoco.mj_step(m, data)
                v_c = observe.contact_point_velocity(data, smap)
                if v_c is None:
                    airborne += dt
                else:
                    slip.add(abs(v_c))
                    if step > first:
                        slip_window.add(abs(v_c))
                    max_depth = max(max_depth, observe.penetration(data))
                if any(abs(data.qpos[i]) > stop for i in balls):
                    at_stop += dt
                if step % CHECK_EVERY == 0 or step == n_steps:
                    if _instability_count(data) > warnings or not np.all(np.isfinite(data.qpos)):
                        status = "non_finite"
                        slip, slip_window, max_depth, airborne, at_stop = sound
                        break
                    checked = step
                    sound = (slip.copy(), slip_window.copy(), max_depth, airborne, at_stop)
                if step >= first and (step - first) % every == 0:
                    sample()
        wall = time.perf_counter() - start
        final = smap.from_mujoco(data)
        if status != "ok":  # MuJoCo has reset the state: what is left of it is no result
            final = np.full(self.dim, np.nan)
        return RigidResult(
            window_t=np.asarray(times), window=np.asarray(states).reshape(-1, self.dim),
            axis_window=np.asarray(axis).reshape(-1, 2), final_state=final, t_final=checked * dt, status=status,
            slip=slip, slip_window=slip_window,
            max_penetration=max_depth, airborne_time=airborne, end_stop_time=at_stop, steps=step, wall_time=wall,
            warnings=messages)


@contextlib.contextmanager
def _collected_warnings():
    """MuJoCo's warnings inside the block, as a list, instead of printed and appended to
    MUJOCO_LOG.TXT in the working folder (its default)."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


def _instability_count(data) -> int:
    """How often MuJoCo has warned of an unstable or non-finite state (it then resets the state)."""
    return sum(int(data.warning[w].number) for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                                      mujoco.mjtWarning.mjWARN_BADQVEL,
                                                      mujoco.mjtWarning.mjWARN_BADQPOS))
