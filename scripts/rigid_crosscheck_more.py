"""The rest of the paper's claims in the 3-D engine (docs/rigid.md, "The paper's other modes in MuJoCo").

Run through ``python scripts/rigid_crosscheck.py --part PART``; each part writes
docs/figures/rigid_crosscheck_<part>.json with its wall time and the machine's
load average:

- ``slow``: the one-rod modes of Fig. 6 at a = 1.9 (1:1 and the stationary
  back-and-forth at ε = 0.019, the stationary back-and-forth at 0.017, the
  drifting one at 0.015), started on the cycle (docs/figures/modes.json),
  300 s in MuJoCo and in the reduced ODE.
- ``switch``: the switching experiment of docs/switching.md: from `SWITCH_Y0`,
  300 s of settling and 45 s or 53 s more at ε = 0.017, then 300 s at 0.02.
  MuJoCo runs the first 353 s once; the state at 345 s and at 353 s (reduced
  coordinates, rolling) starts each run at 0.02. The restart puts the barrel
  back on the ground at its resting depth with no slip, which it has to 10⁻⁵
  m/s there (the record says how far it slipped and whether it was ever in
  the air before the switch). The reduced ODE runs the same protocol.
- ``two_rod``: the two-rod 1:1 at ε = 1.0 and 1:3 at ε = 0.5, kicked (φ' and
  x_1' + 0.05), 300 s.
- ``kicks``: at ε = 0.61 (the paper's 1:9), states sampled over 20 s of the
  two-rod 1:1 and 1:3 there, φ', x_1', x_2' kicked by Gaussian impulses of
  `KICK_SIZES` in turn (seed 0; 48 kicks, half from each), 100 s in MuJoCo
  and in the reduced ODE; each end named by its ⟨v_b⟩ over the last 50 s
  (`classify`), with the winding of (x_1, x_2) per revolution.
  A MuJoCo end that is none of the reduced model's cycles is followed from
  the same kick for 300 s (⟨v_b⟩ and winding over the last 100 s, and ⟨v_b⟩
  over each half of them).
- ``kicks_eps1.5``: the same at ε = 1.5 (the paper's 1:5), from the 1:1 and
  the 0:1 there (`KICK_FROM`).
- ``kicks_eps1.263``: the same at ε = 1.263 (the paper's 1:6), from the 1:1
  and the 0:1, run with ``--kicks 24``; only the first `MAX_FOLLOW` ends
  that are none of the reduced model's cycles are followed for 300 s.
- ``kicks_eps0.76``, ``kicks_eps0.92``, ``kicks_eps1.009``, ``kicks_eps1.122``
  (the paper's 1:13, 1:21, 1:8, 1:7), from the 1:1, the 1:3 and the 0:1, and
  ``kicks_eps1.37`` (its 1:11), from the 1:1 and the 0:1: the same as
  ``kicks_eps1.263``, run with ``--kicks 24`` (the kicks split evenly over
  the attractors of `KICK_FROM`).
- ``small``: the small-basin families of docs/paper.md rows 3 and 14, from
  their catalogue states (`SMALL_MODES`): the two-rod 1:2 at (1.9, 0.5), the
  one-rod 3:9 at the six n_r = 3–4 cells that hold it and the one-rod 1:2 at
  the two of them that hold that; 300 s, started on the cycle.
- ``hop``: where the one-rod 1:1 at a = 1.9 first leaves the ground in MuJoCo:
  from the reduced orbit at each ε of `HOP_EPS` (300 s of the reduced ODE from
  the 1:1 state of ε = 0.25), 60 s in MuJoCo with the default contact, with
  MuJoCo's default (softer) contact, and at μ = 1.
- ``rod_mass``: the one-rod barrel with rods of mass (`ROD_MASSES`, a thin
  cylinder through the axis, `RigidOptions.rod_mass`): the 1:1 and 1:3 of
  (1.9, 0.25) from their massless cycle states, 300 s, and the hop grid's
  1:1 (`HOP_EPS`, 60 s), each beside the reduced ODE of the same barrel
  (`equivalent_params`: M and I_B with the rods' mass and inertia) and the
  massless one. ⟨v_b⟩ over the last whole revolutions within the window.
- ``ball_radius``: the same with solid balls (`BALL_RADII`,
  `RigidOptions.solid_balls`: each ball a sphere sliding on its rod, its
  centre stopping at R − r) in place of the rods' mass, and point balls
  beside them: the reduced ODE of the same barrel raises I_B by (2/5) m r².
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
from rigid_crosscheck import _mean_over_periods

from phasejax import flow
from phasejax.models import get_model
from phasejax.rigid import RigidBarrel, RigidOptions, equivalent_params, required_friction

ROOT = Path(__file__).resolve().parents[1]
SOLVER = flow.Solver(method="tsit5", rtol=1e-8, atol=1e-8)
T1, WINDOW = 300.0, 100.0
PERSIST_TOLERANCE = 0.01  # m/s
SWITCH_Y0 = (0.5756, -0.2513, 0.0, 0.0749, -0.0289)  # phasejax switch's default --y0
SWITCH_SETTLE, SWITCH_TIMES, SWITCH_AFTER = 300.0, (45.0, 53.0), 300.0
KICK_EPS, KICK_SIZES, KICK_T1, KICK_WINDOW = 0.61, (0.5, 1.5, 3.0), 100.0, 50.0
#: the attractors the kicks start from at each ε, and a state the reduced ODE carries onto each in 120 s: a
#: number is the ε of that mode's state in docs/figures/modes.json; the 0:1's state is the catalogue's at (1.9, 0.5)
ZERO_ONE_STATE = (0.7853981633974481, 0.0, 0.0028355909693850425, 3.6429271009143807, -0.10011789330359372,
               0.0028355909693845703, 3.6429271009143815, -0.1001178933035937)
#: the 1:3 at ε = 1.122: modes.json's 1:3 of ε = 1.0 carried 120 s at each of ε = 1.03, 1.06, 1.09, 1.11, 1.122
#: (⟨v_b⟩ 2.8734 m/s, winding −3.00 over the last 20 periods; carried straight from 1.0 it falls on the fast torus)
ONE_THREE_STATE_1122 = (3.8433063050441874, 2.6373893121361003, 0.27866225786683135, -2.3750339325480336,
                        0.09499263245019625, -0.15224553746756506, -5.504585237775016, 0.16396272421574407)
KICK_FROM = {0.61: (("1:1", 1.0), ("1:3", 0.5)), 1.5: (("1:1", 1.0), ("0:1", ZERO_ONE_STATE)),
             1.263: (("1:1", 1.0), ("0:1", ZERO_ONE_STATE)),
             **{eps: (("1:1", 1.0), ("1:3", 1.0), ("0:1", ZERO_ONE_STATE)) for eps in (0.76, 0.92, 1.009)},
             1.122: (("1:1", 1.0), ("1:3", ONE_THREE_STATE_1122), ("0:1", ZERO_ONE_STATE)),
             1.37: (("1:1", 1.0), ("0:1", ZERO_ONE_STATE))}
#: the parts kicks_eps<ε> at these ε follow only this many of their ends that are none of the reduced model's
#: cycles for T1 (at 0.61 and 1.5 every one)
MAX_FOLLOW = {eps: 4 for eps in (0.76, 0.92, 1.009, 1.122, 1.263, 1.37)}
#: the kick parts: `kicks` at KICK_EPS, `kicks_eps<ε>` at the others
KICK_PARTS = {("kicks" if eps == KICK_EPS else f"kicks_eps{eps:g}"): eps for eps in KICK_FROM}
HOP_EPS = (0.25, 0.2625, 0.275, 0.2875, 0.3, 0.3125, 0.325, 0.35)
HOP_T1 = 60.0
#: each rod's mass in part rod_mass (kg): 5 % and 20 % of the barrel's M = 1 kg
ROD_MASSES = (0.05, 0.2)
#: each ball's radius in part ball_radius (m): 5 % and 10 % of the barrel's R = 1 m
BALL_RADII = (0.05, 0.1)
#: the friction needed and the smallest normal force of parts rod_mass and ball_radius: over the last GROUND_SPAN s
#: of the reduced run (longer than the 1:3's period, 3.18 s)
GROUND_SPAN = 4.0
#: (model, a, eps, label, period, ⟨v_b⟩, state) from `phasejax attractors --model MODEL --a A --eps EPS --json`
#: (256 starts, seed 0, certified stable)
SMALL_MODES = (
    ("barrel2", 1.9, 0.5, "1:2", 1.9668767862930863, 3.1944986849030426,
     (3.3391757857976456, 1.935780355074759, -0.018465704248529193, 4.0645321659225475, -0.08066645282541021,
      0.6360429696931594, 1.140278214503172, 0.009582436289824133)),
    ("barrel1", 1.979591836734694, 0.2920995231119301, "3:9", 9.344507065272074, 2.017180338125191,
     (6.172980580233612, 3.090004418874291, -0.14200890850525102, 3.0135630453600792, -0.013402789168283696)),
    ("barrel1", 2.012244897959184, 0.539499444824518, "3:9", 7.798197921228923, 2.417168185770828,
     (3.878544881485247, 0.33858713279224883, 0.06967983666786798, 5.767920291237379, -0.07433706038956878)),
    ("barrel1", 1.979591836734694, 0.3235496047563188, "3:9", 9.085676774184206, 2.0746452234683685,
     (3.8353676590053722, 1.0505340988400382, -0.15761502004818556, 3.048060060502455, -0.041786497286919334)),
    ("barrel1", 1.979591836734694, 0.3583858871890588, "3:9", 8.835932813230901, 2.1332842066559725,
     (3.8926178676414804, 1.0731647976699887, -0.12257689304434863, 3.4156439328363692, -0.04613611452807559)),
    ("barrel1", 2.012244897959184, 0.597586843961872, "3:9", 7.565402743478446, 2.4915469223085998,
     (6.257484461606351, 4.813815805507078, -0.029185564828941003, 5.950347620641051, -0.06295431709769378)),
    ("barrel1", 2.0448979591836736, 0.8121403809978179, "3:9", 6.822711641327089, 2.7627660250745,
     (3.8815052999263697, 0.351470708717144, -0.020590377112610126, 6.985268532040386, -0.11453813768170222)),
    #: the one-rod 1:2 family, in the two cells where the catalogue has it (at ε = 0.358 only its − twin)
    ("barrel1", 1.979591836734694, 0.3235496047563188, "1:2", 2.07329873408377, 3.0305258011727116,
     (5.505501405808099, 3.5789901521715066, -0.01035960812430959, 1.2108258060558226, 0.012768493407984806)),
    ("barrel1", 1.979591836734694, 0.3583858871890588, "1:2", 2.032472902802337, -3.091399299108216,
     (3.777803375620136, -4.203894965798947, 0.08301820159277676, 2.524494578345374, -0.0018458470412948428)),
)


def _modes():
    return json.loads((ROOT / "docs" / "figures" / "modes.json").read_text())


def _mode(model, eps, label):
    for row in _modes():
        if row["model"] == model and row["eps"] == eps and row.get("label") == label:
            return row
    raise KeyError(f"no {model} {label} at eps {eps} in docs/figures/modes.json")


def winding_per_revolution(window):
    """(turns of (x_1, x_2) about the origin, barrel revolutions) over the window (two rods)."""
    angle = np.unwrap(np.arctan2(window[:, 5], window[:, 2]))
    return float((angle[-1] - angle[0]) / (2 * math.pi)), float((window[-1, 0] - window[0, 0]) / (2 * math.pi))


def _summary(t, window, R, period):
    """⟨v_b⟩ (over whole periods where a period is given), v_b's range, and for two rods the winding."""
    velocity = (_mean_over_periods(t, window, period) if period else
                float(R * (window[-1, 0] - window[0, 0]) / (t[-1] - t[0])))
    out = {"mean_velocity": velocity, "v_b_min": float(R * window[:, 1].min()),
           "v_b_max": float(R * window[:, 1].max())}
    if window.shape[1] == 8:
        turns, revolutions = winding_per_revolution(window)
        out.update(winding=turns, revolutions=revolutions,
                   winding_per_revolution=turns / revolutions if abs(revolutions) > 0.5 else None)
    return out


def mujoco_row(model, params, y0, t1, window, period=None, options=RigidOptions()):
    result = RigidBarrel(model, params, options).run(np.asarray(y0, float), t1, window=window, save_dt=1e-3)
    row = {"status": result.status, "slip_max": result.slip.max, "slip_mean": result.slip.mean,
           "airborne_time": result.airborne_time, "end_stop_time": result.end_stop_time,
           "max_penetration": result.max_penetration, "wall_time": result.wall_time,
           "final_state": result.final_state.tolist(), "options": options.as_dict()}
    if result.status == "ok":
        row.update(_summary(result.window_t, result.window, float(params.R), period))
    return row, result


def reduced_row(model, params, y0, t1, window, period=None):
    result = flow.integrate(model, params, np.asarray(y0, float), t1, window=window, save_dt=1e-3, solver=SOLVER)
    row = {"status": flow.Status(int(result.status)).label, "final_state": np.asarray(result.final_state).tolist()}
    if row["status"] == "ok":
        row.update(_summary(np.asarray(result.window_t), np.asarray(result.window), float(params.R), period))
    return row


def _ground(model, params, state, period):
    orbit = flow.integrate(model, params, np.asarray(state, float), period, window=period, save_dt=0.002,
                           solver=SOLVER)
    need, lowest = required_friction(model, params, np.asarray(orbit.window))
    return {"required_friction": None if math.isinf(need) else need, "min_normal_force": lowest}


def _persists(row, cycle_velocity):
    return bool(row["status"] == "ok" and abs(row["mean_velocity"] - cycle_velocity) < PERSIST_TOLERANCE
                and row["airborne_time"] == 0 and row["end_stop_time"] == 0)


def _cycle_rows(cases, kick=None):
    rows = []
    for model_name, a, eps, label, period, velocity, state in cases:
        model = get_model(model_name)
        params = model.default_params().replace(a=a, eps=eps)
        y0 = np.asarray(state, float) + (0 if kick is None else kick)
        reduced = reduced_row(model, params, y0, T1, WINDOW, period)
        mujoco, _ = mujoco_row(model, params, y0, T1, WINDOW, period)
        mujoco["persists"] = _persists(mujoco, velocity)
        row = {"model": model_name, "a": a, "eps": eps, "label": label, "period": period,
               "cycle_mean_velocity": velocity, "state": list(state),
               "kick": None if kick is None else kick.tolist(), **_ground(model, params, state, period),
               "reduced": reduced, "mujoco": mujoco}
        rows.append(row)
        print(f"{model_name} a {a:g} eps {eps:g} {label}: cycle {velocity:.5f}, reduced {reduced.get('mean_velocity')}"
              f", mujoco {mujoco.get('mean_velocity')} air {mujoco['airborne_time']:.2f} s slip max "
              f"{mujoco['slip_max']:.2e} persists {mujoco['persists']}; min N {row['min_normal_force']:.2f}",
              flush=True)
    return rows


def part_slow():
    cases = [("barrel1", 1.9, eps, label) for eps, label in ((0.019, "1:1"), (0.019, "0:3"), (0.017, "0:3"),
                                                              (0.015, "1:1"))]
    modes = [_mode(m, eps, label) for m, _, eps, label in cases]
    return {"rows": _cycle_rows([(m, a, eps, label, r["period"], r["mean_velocity"], r["state"])
                                 for (m, a, eps, label), r in zip(cases, modes)]), "t1": T1, "window": WINDOW}


def part_two_rod():
    kick = np.zeros(8)
    kick[[1, 3]] = 0.05
    modes = [_mode("barrel2", 1.0, "1:1"), _mode("barrel2", 0.5, "1:3")]
    return {"rows": _cycle_rows([("barrel2", r["a"], r["eps"], r["label"], r["period"], r["mean_velocity"],
                                  r["state"]) for r in modes], kick), "t1": T1, "window": WINDOW}


def part_small():
    return {"rows": _cycle_rows(SMALL_MODES), "t1": T1, "window": WINDOW}


def part_switch():
    model = get_model("barrel1")
    before = model.default_params().replace(a=1.9, eps=0.017)
    after = model.default_params().replace(a=1.9, eps=0.02)
    t_end = SWITCH_SETTLE + max(SWITCH_TIMES)
    lead, result = mujoco_row(model, before, SWITCH_Y0, t_end, max(SWITCH_TIMES) - min(SWITCH_TIMES) + 1.0)
    runs = []
    for t_switch in SWITCH_TIMES:
        t = SWITCH_SETTLE + t_switch
        mujoco_state = result.window[int(np.argmin(np.abs(result.window_t - t)))]
        reduced_state = np.asarray(flow.integrate(model, before, np.asarray(SWITCH_Y0), t,
                                                  solver=SOLVER).final_state)
        mujoco, _ = mujoco_row(model, after, mujoco_state, SWITCH_AFTER, WINDOW)
        reduced = reduced_row(model, after, reduced_state, SWITCH_AFTER, WINDOW)
        for row in (mujoco, reduced):
            row["direction"] = int(np.sign(round(row["mean_velocity"], 3))) if "mean_velocity" in row else None
        runs.append({"t_switch": t_switch, "state_at_switch": {"mujoco": mujoco_state.tolist(),
                                                              "reduced": reduced_state.tolist()},
                     "state_difference": float(np.max(np.abs(mujoco_state - reduced_state))),
                     "mujoco": mujoco, "reduced": reduced})
        print(f"switch at {t_switch:g}: mujoco {mujoco.get('mean_velocity')} (air {mujoco['airborne_time']} s), "
              f"reduced {reduced.get('mean_velocity')}; states apart by {runs[-1]['state_difference']:.2e}",
              flush=True)
    lead.pop("final_state")
    return {"y0": list(SWITCH_Y0), "settle": SWITCH_SETTLE, "eps_before": 0.017, "eps_after": 0.02,
            "after": SWITCH_AFTER, "window": WINDOW, "before_switch_mujoco": lead, "runs": runs}


def classify(row, reference):
    """The end of a kicked run: the nearest of the reduced model's attractors by ⟨v_b⟩ (within 2 %), with the
    winding of (x_1, x_2) per revolution as the 1:M count."""
    if row["status"] != "ok":
        return row["status"]
    v = row["mean_velocity"]
    if abs(v) < 1e-3:
        return "at rest (0:1)"
    for label, velocity in reference.items():
        if abs(abs(v) - velocity) < 0.02 * velocity:
            return label
    ratio = row.get("winding_per_revolution")
    return f"other (winding per revolution {ratio:.2f})" if ratio is not None else "other (less than half a turn)"


def part_kicks(n_kicks, eps=KICK_EPS, max_follow=None):
    model = get_model("barrel2")
    params = model.default_params().replace(a=1.9, eps=eps)
    rng = np.random.default_rng(0)
    references, starts, sources = {}, [], []
    for label, state in KICK_FROM[eps]:
        if isinstance(state, float):
            state = _mode("barrel2", state, label)["state"]
        onto = flow.integrate(model, params, np.asarray(state, float), 120.0, window=20.0, save_dt=0.01,
                              solver=SOLVER)
        window = np.asarray(onto.window)
        if label != "0:1":
            references[label] = float(params.R * (window[-1, 0] - window[0, 0]) / 20.0)
        per_attractor = n_kicks // len(KICK_FROM[eps])
        starts += [window[i] for i in rng.integers(0, len(window), per_attractor)]
        sources += [label] * per_attractor
    sizes = np.resize(np.array(KICK_SIZES), len(starts))  # the sizes in turn, on every attractor
    y0 = np.array(starts)
    y0[:, [1, 3, 6]] += rng.normal(size=(len(starts), 3)) * sizes[:, None]
    reduced = flow.integrate(model, params, y0, KICK_T1, window=KICK_WINDOW, save_dt=1e-3, solver=SOLVER)
    rows = []
    for i, start in enumerate(y0):
        red = {"status": flow.Status(int(reduced.status[i])).label}
        if red["status"] == "ok":
            red.update(_summary(np.asarray(reduced.window_t), np.asarray(reduced.window[i]), float(params.R), None))
        mj, _ = mujoco_row(model, params, start, KICK_T1, KICK_WINDOW)
        mj.pop("final_state")
        red["outcome"], mj["outcome"] = classify(red, references), classify(mj, references)
        followed = sum("long" in r["mujoco"] for r in rows)
        if mj["outcome"].startswith("other") and (max_follow is None or followed < max_follow):
            # none of the reduced model's cycles: followed for T1, over WINDOW
            long_row, long_run = mujoco_row(model, params, start, T1, WINDOW)
            long_row.pop("final_state")
            if long_row["status"] == "ok":  # ⟨v_b⟩ over each half of the window: equal where the motion is steady
                half = len(long_run.window_t) // 2
                long_row["half_window_velocities"] = [
                    float(params.R * (w[-1, 0] - w[0, 0]) / (t[-1] - t[0]))
                    for t, w in ((long_run.window_t[:half + 1], long_run.window[:half + 1]),
                                 (long_run.window_t[half:], long_run.window[half:]))]
            mj["long"] = long_row
        rows.append({"from": sources[i], "kick_size": float(sizes[i]),
                     "y0": start.tolist(), "reduced": red, "mujoco": mj})
        print(f"kick {i} ({rows[-1]['from']}, {sizes[i]:g}): reduced {red['outcome']}, mujoco {mj['outcome']} "
              f"(v {mj.get('mean_velocity')}, winding/rev {mj.get('winding_per_revolution')}, air "
              f"{mj['airborne_time']:.1f} s)", flush=True)
    return {"eps": eps, "kick_sizes": list(KICK_SIZES), "t1": KICK_T1, "window": KICK_WINDOW,
            "max_follow": max_follow, "reference_velocities": references, "rows": rows}


def part_hop():
    model = get_model("barrel1")
    state = np.asarray(_mode("barrel1", 0.25, "1:1")["state"])
    params = model.default_params().replace(a=1.9, eps=np.asarray(HOP_EPS))
    onto = np.asarray(flow.integrate(model, params, state, T1, solver=SOLVER).final_state)
    settings = {"default": RigidOptions(), "soft contact (MuJoCo default solref, solimp)":
                RigidOptions(timeconst=0.02, impedance=(0.9, 0.95, 0.001)), "mu = 1": RigidOptions(friction=1.0)}
    rows = []
    for eps, y0 in zip(HOP_EPS, onto):
        p = model.default_params().replace(a=1.9, eps=eps)
        reduced = reduced_row(model, p, y0, HOP_T1, HOP_T1 / 2)
        row = {"eps": eps, "y0": y0.tolist(), **_ground(model, p, y0, 3.0), "reduced": reduced, "mujoco": {}}
        for name, options in settings.items():
            mj, _ = mujoco_row(model, p, y0, HOP_T1, HOP_T1 / 2, options=options)
            mj.pop("final_state")
            row["mujoco"][name] = mj
        rows.append(row)
        print(f"eps {eps:g}: min N {row['min_normal_force']:.2f}, reduced v {reduced.get('mean_velocity')}; "
              + "; ".join(f"{k}: v {r.get('mean_velocity')} air {r['airborne_time']:.2f} slip {r['slip_max']:.1e}"
                          for k, r in row["mujoco"].items()), flush=True)
    return {"t1": HOP_T1, "window": HOP_T1 / 2, "settle_reduced": T1, "rows": rows}


def mean_over_revolutions(t, window, R):
    """R 2π n / (time of the last n whole revolutions) within the window (n >= 1), else R Δφ / Δt: for a cycle
    of one revolution per period, its ⟨v_b⟩ whatever the period."""
    phi = window[:, 0] * np.sign(window[-1, 0] - window[0, 0])
    n = math.floor((phi[-1] - phi[0]) / (2 * math.pi))
    if n < 1:
        return float(R * (window[-1, 0] - window[0, 0]) / (t[-1] - t[0]))
    target = phi[-1] - 2 * math.pi * n
    i = int(np.searchsorted(phi, target))  # phi rises over whole revolutions; interpolate the crossing
    i = min(max(i, 1), len(phi) - 1)
    t_start = t[i - 1] + (target - phi[i - 1]) / (phi[i] - phi[i - 1]) * (t[i] - t[i - 1])
    return float(np.sign(window[-1, 0] - window[0, 0]) * R * 2 * math.pi * n / (t[-1] - t_start))


def _rod_row(model, params, y0, t1, window, rod_mass):
    """MuJoCo with `rod_mass` beside the reduced ODE of the same barrel (`equivalent_params`)."""
    return {"rod_mass": rod_mass, **_matched_row(model, params, y0, t1, window, RigidOptions(rod_mass=rod_mass))}


def _matched_row(model, params, y0, t1, window, options):
    """MuJoCo with `options` beside the reduced ODE of the barrel `equivalent_params` makes of it."""
    matched = equivalent_params(model, params, options)
    mj, run = mujoco_row(model, params, y0, t1, window, options=options)
    mj.pop("final_state")
    result = flow.integrate(model, matched, np.asarray(y0, float), t1, window=window, save_dt=1e-3, solver=SOLVER)
    reduced = {"status": flow.Status(int(result.status)).label}
    R = float(params.R)
    if mj["status"] == "ok":
        mj["mean_velocity_revolutions"] = mean_over_revolutions(run.window_t, run.window, R)
        mj["x_abs_max"] = float(np.max(np.abs(run.window[:, 2::3])))  # the balls' farthest reach in the window
    if reduced["status"] == "ok":
        t, states = np.asarray(result.window_t), np.asarray(result.window)
        reduced.update(_summary(t, states, R, None), mean_velocity_revolutions=mean_over_revolutions(t, states, R))
        need, lowest = required_friction(model, matched, states[t >= t[-1] - GROUND_SPAN])
        reduced.update(required_friction=None if math.isinf(need) else need, min_normal_force=lowest)
    return {"M": float(matched.M), "inertia_factor": float(matched.inertia_factor), "mujoco": mj, "reduced": reduced}


def _cycle_rows(model, params, values, row_of, describe):
    """The 1:1 and 1:3 of ε = 0.25, each run T1 s from its cycle as `row_of(model, params, state,
    T1, WINDOW, value)` for each of `values`; one printed line per cycle (`describe(run)` each)."""
    cycles = []
    for label in ("1:1", "1:3"):
        mode = _mode("barrel1", 0.25, label)
        row = {"label": label, "state": mode["state"], "cycle_mean_velocity": mode["mean_velocity"],
               "runs": [row_of(model, params, mode["state"], T1, WINDOW, value) for value in values]}
        cycles.append(row)
        print(f"{label}: " + "; ".join(describe(r) for r in row["runs"]), flush=True)
    return cycles


def _hop_rows(model, values, options_of, row_of, name):
    """The hop-onset runs of one departure at each of its `values`: the 1:1 of ε = 0.25 settled
    for T1 s at each of HOP_EPS in the reduced model of the barrel `options_of(value)` makes
    (`equivalent_params`), then `row_of(model, params, y0, HOP_T1, HOP_T1 / 2, value)` from there."""
    state = np.asarray(_mode("barrel1", 0.25, "1:1")["state"])
    hop = []
    for value in values:
        matched = equivalent_params(model, model.default_params().replace(a=1.9, eps=np.asarray(HOP_EPS)),
                                    options_of(value))
        onto = np.asarray(flow.integrate(model, matched, state, T1, solver=SOLVER).final_state)
        for eps, y0 in zip(HOP_EPS, onto):
            row = {"eps": eps, "y0": y0.tolist(),
                   **row_of(model, model.default_params().replace(a=1.9, eps=eps), y0, HOP_T1, HOP_T1 / 2, value)}
            hop.append(row)
            print(f"hop {name} {value:g} eps {eps:g}: needs mu {row['reduced'].get('required_friction')}, "
                  f"min N {row['reduced'].get('min_normal_force')}; mujoco air "
                  f"{row['mujoco']['airborne_time']:.2f} s slip {row['mujoco']['slip_max']:.1e}", flush=True)
    return hop


def part_rod_mass():
    model = get_model("barrel1")
    params = model.default_params().replace(a=1.9, eps=0.25)
    cycles = _cycle_rows(model, params, (0.0,) + ROD_MASSES, _rod_row, lambda r: (
        f"rod {r['rod_mass']:g} kg: mujoco {r['mujoco'].get('mean_velocity_revolutions')} (air "
        f"{r['mujoco']['airborne_time']:.2f} s, slip {r['mujoco']['slip_max']:.1e}), reduced "
        f"{r['reduced'].get('mean_velocity_revolutions')}"))
    hop = _hop_rows(model, ROD_MASSES, lambda m: RigidOptions(rod_mass=m), _rod_row, "rod")
    return {"a": 1.9, "rod_masses": list(ROD_MASSES), "t1": T1, "window": WINDOW, "hop_t1": HOP_T1,
            "hop_window": HOP_T1 / 2, "settle_reduced": T1, "cycles": cycles, "hop": hop}


def _ball_options(radius):
    """Point balls (the default options) at radius 0, else solid balls of that radius."""
    return RigidOptions(ball_radius=radius, solid_balls=True) if radius > 0 else RigidOptions()


def _ball_row(model, params, y0, t1, window, radius):
    row = {"ball_radius": radius, **_matched_row(model, params, y0, t1, window, _ball_options(radius))}
    row["mujoco"]["ball_stop"] = float(params.R) - radius
    return row


def part_ball_radius():
    model = get_model("barrel1")
    params = model.default_params().replace(a=1.9, eps=0.25)
    cycles = _cycle_rows(model, params, (0.0,) + BALL_RADII, _ball_row, lambda r: (
        f"ball r {r['ball_radius']:g} m: mujoco {r['mujoco'].get('mean_velocity_revolutions')} (air "
        f"{r['mujoco']['airborne_time']:.2f} s, at the stops {r['mujoco']['end_stop_time']:g} s, |x| <= "
        f"{r['mujoco'].get('x_abs_max')}), reduced {r['reduced'].get('mean_velocity_revolutions')}"))
    hop = _hop_rows(model, BALL_RADII, _ball_options, _ball_row, "ball r")
    return {"a": 1.9, "ball_radii": list(BALL_RADII), "t1": T1, "window": WINDOW, "hop_t1": HOP_T1,
            "hop_window": HOP_T1 / 2, "settle_reduced": T1, "cycles": cycles, "hop": hop}


def run_part(part, out: Path, n_kicks=48):
    start = time.perf_counter()
    result = {"slow": part_slow, "switch": part_switch, "two_rod": part_two_rod, "small": part_small,
              "hop": part_hop, "rod_mass": part_rod_mass, "ball_radius": part_ball_radius,
              **{name: (lambda eps=eps: part_kicks(n_kicks, eps, MAX_FOLLOW.get(eps)))
                 for name, eps in KICK_PARTS.items()}}[part]()
    result.update(part=part, persist_tolerance=PERSIST_TOLERANCE, elapsed=time.perf_counter() - start,
                  load_average_at_end=list(os.getloadavg()))
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"rigid_crosscheck_{part}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {path} in {result['elapsed']:.0f} s")
    return result
