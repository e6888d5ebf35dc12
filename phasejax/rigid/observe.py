"""What the 3-D model shows that the reduced model assumes away: slip at the
contact, the cylinder sinking into the soft ground, and the energy.

**Slip.** The barrel's material point at a contact point c moves at

    v_c = X' + (Z_axis − z_c) φ'        (along x; Z_axis = R + Z the axis's height)

(the rotation about −y at rate φ' moves a point a depth h below the axis at
+h φ' along x). The ground is at rest, so v_c is the slip velocity; rolling
without slipping is v_c = 0, i.e. X' = −R φ' when the contact is at the
ground's surface. MuJoCo's contact point lies halfway into the overlap of the
two surfaces; its height is read from the contact.

**Energy.** MuJoCo's kinetic energy and its gravitational potential
(Σ m g z over the bodies, z the height of each centre of mass above the
ground) plus the actuator's potential of docs/model.md, m U(x_k, b_k) with
U/m = Ω² [x²/2 + R x − (2R/a) log(1 + e^{a(x − b)})]: the sum is constant
when Ψ = Γ = ε = 0 but for what the contact and the end stops dissipate.
"""

from __future__ import annotations

import math

import mujoco


def contact_point_velocity(data, state_map) -> float | None:
    """v_c of the first contact between barrel and ground (they share one height), or None
    when the barrel does not touch the ground."""
    if data.ncon == 0:
        return None
    depth = state_map.R + data.qpos[state_map.z_pos] - data.contact.pos[0, 2]
    return float(data.qvel[state_map.x_vel] + depth * data.qvel[state_map.phi_vel])


def penetration(data) -> float:
    """How deep the cylinder is in the ground (m): minus the contact's signed distance, 0 if none."""
    return max(0.0, -float(data.contact.dist[0])) if data.ncon else 0.0


def log1p_exp(z: float) -> float:
    """log(1 + e^z) without overflow."""
    return max(z, 0.0) + math.log1p(math.exp(-abs(z)))


def actuator_potential(y, params: dict[str, float], n_rods: int) -> float:
    """Σ_k m U(x_k, b_k): the actuator's potential with b frozen and Γ = 0 (docs/model.md, "Energy")."""
    a, R, m, omega2 = params["a"], params["R"], params["m"], params["omega2"]
    total = 0.0
    for k in range(n_rods):
        x, b = y[2 + 3 * k], y[4 + 3 * k]
        total += m * omega2 * (0.5 * x * x + R * x - (2.0 * R / a) * log1p_exp(a * (x - b)))
    return total


def mechanical_energy(mj_model, data) -> tuple[float, float]:
    """(kinetic, gravitational potential) as MuJoCo computes them for the current state."""
    mujoco.mj_forward(mj_model, data)
    mujoco.mj_energyPos(mj_model, data)
    mujoco.mj_energyVel(mj_model, data)
    return float(data.energy[1]), float(data.energy[0])
