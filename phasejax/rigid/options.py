"""The settings of the 3-D model that the reduced model has no counterpart for:
the ground contact, MuJoCo's integrator, and the size of the drawn bodies.

The defaults make the contact stiff and the friction high, so that the barrel
rolls without slipping as the reduced model assumes (docs/rigid.md, "Contact"):

- `friction` μ: Coulomb friction between barrel and ground. The one-rod 1:1 mode
  at a = 1.9, ε = 0.25 needs |F_t|/N up to 1.50 to roll without slipping
  (`phasejax.rigid.ground.required_friction`), so the default is 2.
- `timeconst`, `dampratio`: MuJoCo's solref of the contact and of the rods' end
  stops. The constraint relaxes like a damped oscillator of this time constant;
  MuJoCo raises time constants below two time steps to 2 dt, and the default
  (None) is that stiffest value, 2 dt.
- `impedance` (d_min, d_max, width): MuJoCo's solimp. d is the fraction of the
  force that would hold the constraint exactly; 0.99–0.999 leaves 0.1–1 % of
  it soft.
- `timestep`, `integrator`: MuJoCo's step (at most 0.01 s) and integrator. RK4 is the default: the
  first-order integrators (Euler, implicitfast) end 6000 times further from the
  reduced ODE after 20 s at this step (docs/rigid.md, "Validation").
- `cone`: the friction cone, "elliptic" (Coulomb's exactly) or "pyramidal".
- `noslip_iterations`: MuJoCo's post-processing that removes the soft contact's
  residual slip (0: off, the soft contact alone).
- `ball_radius`, `barrel_length`: the drawn sphere of each ball (its inertia
  (2/5) m r² is taken out of the barrel's, so the total is exact) and the
  cylinder's length along its axis (contact and drawing only: the barrel's
  inertia is set explicitly).
- `solid_balls`: False (the default), the balls are points as in the reduced
  model and their spheres only drawn; True, each ball is a solid sphere of
  radius `ball_radius` sliding on its rod without spinning relative to it:
  its inertia (2/5) m r² about the axis is added to the barrel's, and its
  centre stops at ±(R − r), where the sphere meets the barrel's wall (a
  departure from the reduced model, which `mjcf.equivalent_params` matches
  by raising I_B).
- `rod_mass` (kg, each rod): the reduced model's rods are massless, and so are
  the MuJoCo model's at the default 0. Above 0 each rod is a thin uniform
  cylinder of that mass through the axis, fixed to the barrel (`mjcf.py`): a
  departure from the reduced model, which `mjcf.equivalent_params` says how to
  match.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import ParameterError

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
#: the coarsest MuJoCo step accepted (s)
MAX_TIMESTEP = 0.01
CONES = ("elliptic", "pyramidal")


@dataclasses.dataclass(frozen=True)
class RigidOptions:
    """Contact, integrator and body sizes of the MuJoCo barrel (module docstring)."""

    friction: float = 2.0
    timestep: float = 1e-3
    timeconst: float | None = None
    dampratio: float = 1.0
    impedance: tuple[float, float, float] = (0.99, 0.999, 0.001)
    integrator: str = "RK4"
    cone: str = "elliptic"
    noslip_iterations: int = 0
    ball_radius: float = 0.05
    barrel_length: float = 0.4
    rod_mass: float = 0.0
    solid_balls: bool = False

    def replace(self, **changes) -> "RigidOptions":
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            allowed = ", ".join(f.name for f in dataclasses.fields(self))
            raise ParameterError(unknown[0], changes[unknown[0]], f"one of {allowed}")
        return dataclasses.replace(self, **changes)

    @property
    def contact_timeconst(self) -> float:
        """The time constant in use: `timeconst`, or 2 `timestep` where it is None."""
        return 2.0 * self.timestep if self.timeconst is None else self.timeconst

    def as_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["timeconst"] = self.contact_timeconst
        out["impedance"] = list(self.impedance)
        return out

    def validate(self) -> "RigidOptions":
        """Raise `ParameterError` naming the first setting out of range."""
        for name in ("friction", "timestep", "timeconst", "dampratio", "ball_radius", "barrel_length"):
            value = getattr(self, name)
            if name == "timeconst" and value is None:
                continue
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "finite and > 0")
        if isinstance(self.rod_mass, bool) or not (isinstance(self.rod_mass, (int, float))
                                                   and math.isfinite(self.rod_mass) and self.rod_mass >= 0):
            raise ParameterError("rod_mass", self.rod_mass, "finite and >= 0 (kg, each rod; 0: massless rods, "
                                 "as in the reduced model)")
        if not isinstance(self.solid_balls, bool):
            raise ParameterError("solid_balls", self.solid_balls, "True or False (True: each ball a solid sphere "
                                 "of radius ball_radius whose inertia counts; False: point balls, as in the reduced "
                                 "model)")
        if self.timestep > MAX_TIMESTEP:
            raise ParameterError("timestep", self.timestep, f"<= {MAX_TIMESTEP:g} s (the reduced model's own RK4 step; "
                                 "the contact's time constant follows it, and the actuator's period is 0.44 s)")
        if self.contact_timeconst < 2 * self.timestep:
            raise ParameterError("timeconst", self.timeconst,
                                 f">= 2 timestep = {2 * self.timestep:g} s (MuJoCo would raise it there itself)")
        try:
            d_min, d_max, width = (float(v) for v in self.impedance)
        except (TypeError, ValueError):
            d_min = d_max = width = math.nan
        if not (0 < d_min <= d_max < 1 and width > 0):
            raise ParameterError("impedance", self.impedance, "(d_min, d_max, width) with 0 < d_min <= d_max < 1 "
                                 "and width > 0")
        if self.integrator not in INTEGRATORS:
            raise ParameterError("integrator", self.integrator, f"one of {', '.join(INTEGRATORS)}")
        if self.cone not in CONES:
            raise ParameterError("cone", self.cone, f"one of {', '.join(CONES)}")
        if isinstance(self.noslip_iterations, bool) or not (isinstance(self.noslip_iterations, int)
                                                            and self.noslip_iterations >= 0):
            raise ParameterError("noslip_iterations", self.noslip_iterations, "an integer >= 0")
        return self
