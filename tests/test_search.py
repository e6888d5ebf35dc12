"""The attractor search's sampling box, seeds, and starting cycles from a state
(docs/attractors.md, section 1)."""

import json
import math

import pytest

from phasejax.attractors import catalogue, default_box
from phasejax.cli import main

# a state on the stable one-rod 1:1 cycle at a = 1.9, eps = 0.9 (phasejax cycle; period 1.081649 s)
ROLL_1P9_0P9 = [2.596581, 4.516819, -0.000270, 4.395401, -0.142359]


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def test_default_box_scales_with_the_actuator(barrel1, barrel2, fixed_rod):
    p = barrel1.default_params()
    box = default_box(barrel1, p)
    assert box["dphi"] == pytest.approx((-math.sqrt(200) / 2, math.sqrt(200) / 2))
    assert box["dx"] == (-2.0, 2.0)
    assert box["x"] == (-0.5, 0.5) and box["b"] == (-0.5, 0.5)
    stiff = default_box(barrel2, barrel2.default_params().replace(omega2=400.0, R=2.0))
    assert stiff["dphi"] == pytest.approx((-10.0, 10.0)) and stiff["x2"] == (-1.0, 1.0)
    # the phase-diagram jobs' box, and the fixed rod's, are the fixed ones
    assert default_box(barrel1, p, scaled=False)["dphi"] == (-4.0, 4.0)
    assert default_box(barrel1, p, scaled=False) == box | {"dphi": (-4.0, 4.0)}
    assert default_box(fixed_rod, fixed_rod.default_params())["v"] == (-2.0, 2.0)


def test_seeds_add_attractors_but_not_basin(barrel1):
    """A narrow box misses the fast 1:1 mode at eps = 0.9; a seed on it adds
    it with basin 0 and a note, and leaves the sampled basins as they were."""
    p = barrel1.default_params().replace(a=1.9, eps=0.9)
    narrow = default_box(barrel1, p, scaled=False)
    plain = catalogue(barrel1, p, n_ic=16, seed=3, box=narrow, certify=False)
    seeded = catalogue(barrel1, p, n_ic=16, seed=3, box=narrow, seeds=[ROLL_1P9_0P9], certify=False)
    assert "rolling" not in {a.kind for a in plain.attractors}
    rolling = [a for a in seeded.attractors if a.kind == "rolling"]
    assert len(rolling) == 1 and rolling[0].label == "1:1" and rolling[0].count == 0
    assert rolling[0].basin_fraction == 0.0 and "seed" in rolling[0].note
    assert seeded.n_ic == 16 and len(seeded.labels) == 16 and seeded.stats["n_seeds"] == 1
    assert sorted(a.count for a in seeded.attractors if a.count) == sorted(a.count for a in plain.attractors)


def test_attractors_cli_box_and_seed_state(capsys):
    state = ",".join(map(str, ROLL_1P9_0P9))
    code, out, err = run_cli(capsys, "attractors", "--model", "barrel1", "--a", "1.9", "--eps", "0.9", "--n-ic", "16",
                             "--seed", "3", "--box", "dphi=-4,4", "--box", "dx=-2,2", "--seed-state", state,
                             "--no-certify", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["box"]["dphi"] == [-4.0, 4.0] and doc["box"]["x"] == [-0.5, 0.5]
    assert doc["n_ic"] == 16
    assert any(a["kind"] == "rolling" and a["label"] == "1:1" for a in doc["attractors"])
    for bad, named in ((["--box", "dphi=7,-7"], "LO <= HI"), (["--box", "zeta=0,1"], "one of phi"),
                       (["--box", "dphi"], "NAME=LO,HI"), (["--seed-state", "1,2"], "needs 5 numbers")):
        code, out, err = run_cli(capsys, "attractors", "--model", "barrel1", *bad)
        assert code == 2 and named in err, err


@pytest.mark.slow  # shoots the fast modes from the default catalogue
def test_cycle_from_a_state_and_the_fast_mode_by_default(capsys):
    """`cycle --y0` shoots the orbit the state settles on; `cycle --mode 1:1`
    at eps = 0.9 finds the fast mode in the default catalogue (it failed with
    the old box: "mode must be one of the periodic modes found here: 0:1")."""
    state = ",".join(map(str, ROLL_1P9_0P9))
    code, out, err = run_cli(capsys, "cycle", "--model", "barrel1", "--a", "1.9", "--eps", "0.9", "--y0", state,
                             "--json")
    assert code == 0, err
    from_state = json.loads(out)
    assert from_state["label"] == "1:1" and from_state["stable"]
    assert from_state["period"] == pytest.approx(1.081649, abs=1e-5)
    assert 0 <= from_state["state"][0] < 2 * math.pi + 1.0
    code, out, err = run_cli(capsys, "cycle", "--model", "barrel1", "--a", "1.9", "--eps", "0.9", "--mode", "1:1",
                             "--json")
    assert code == 0, err
    by_mode = json.loads(out)
    assert by_mode["period"] == pytest.approx(from_state["period"], abs=1e-8)
    assert by_mode["mean_velocity"] == pytest.approx(5.8089, abs=1e-3)
    code, out, err = run_cli(capsys, "cycle", "--model", "barrel1", "--a", "1.9", "--eps", "0.9")
    assert code == 2 and "--y0" in err
    code, out, err = run_cli(capsys, "cycle", "--model", "barrel1", "--a", "1.9", "--eps", "0.9", "--y0", state,
                             "--mode", "1:3")
    assert code == 2 and "1:1" in err


@pytest.mark.slow  # the default catalogue near the fast mode's fold, certified
@pytest.mark.parametrize("eps", [0.9, 0.97])
def test_default_catalogue_finds_the_fast_one_rod_mode(barrel1, eps):
    """With defaults (seed 0) the catalogue lists the 1:1 mode continuation finds
    up to its fold at eps = 0.975 (4.7 % of the starts at 0.9; at 0.97 one start
    of 256, and other sampler seeds can miss it: docs/attractors.md)."""
    p = barrel1.default_params().replace(a=1.9, eps=eps)
    cat = catalogue(barrel1, p, certify=False)
    fast = [a for a in cat.attractors if a.kind == "rolling" and a.label == "1:1"]
    assert fast and all(abs(a.mean_velocity) > 5.5 for a in fast)


def test_continue_needs_a_mode_or_a_state(capsys):
    code, out, err = run_cli(capsys, "continue", "--model", "barrel1", "--a", "1.9", "--eps", "0.9")
    assert code == 2 and "--mode" in err and "--y0" in err
    code, out, err = run_cli(capsys, "continue", "--model", "barrel1", "--a", "1.9", "--eps", "0.9", "--y0", "1,2")
    assert code == 2 and "needs 5 numbers" in err


@pytest.mark.slow  # the two-rod catalogue at its defaults, certified
def test_default_catalogue_finds_the_two_rod_fast_modes(barrel2):
    """The two-rod barrel at (1.9, 1.0): the 1:1 (⟨v_b⟩ ≈ 5.80 m/s, φ' beyond the
    old box's 4 rad/s) and the 1:3 (2.77 m/s) with defaults."""
    cat = catalogue(barrel2, barrel2.default_params().replace(a=1.9, eps=1.0), certify=False)
    rolling = {(a.label, round(abs(a.mean_velocity), 1)) for a in cat.attractors if a.kind == "rolling"}
    assert {("1:1", 5.8), ("1:3", 2.8)} <= rolling
