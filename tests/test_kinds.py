"""Attractor kinds (`attractors.kinds.Kind`), sweep class records (`sweeps.classes`) and the
grouping options: stored names must read as they did when kinds were plain strings."""

import json
from pathlib import Path

import numpy as np
import pytest

from phasejax.attractors import Attractor, GroupingOptions, Kind
from phasejax.attractors.classify import Outcome
from phasejax.attractors.detect import Features
from phasejax.attractors.group import _feature_clusters, _keys, symmetry_classes
from phasejax.models import ParameterError, get_model
from phasejax.sweeps.classes import AttractorClass, ClassRegistry

NAMES = ["fixpoint", "cycle", "rolling", "backforth_stationary", "backforth_drifting", "quasiperiodic", "chaotic",
         "unresolved", "diverged"]
SNAPSHOT = json.loads((Path(__file__).parent / "snapshots" / "ci_snapshot.json").read_text())


def test_kinds_are_their_names_in_text_json_and_arrays():
    assert [k.value for k in Kind] == NAMES
    for name in NAMES:
        kind = Kind(name)
        assert kind == name and str(kind) == name and f"{kind}" == name and f"{kind:>20}" == f"{name:>20}"
        assert json.dumps({"kind": kind}) == json.dumps({"kind": name})
    stored = np.array([Kind.ROLLING, Kind("fixpoint")])
    assert stored.dtype.kind == "U" and list(stored) == ["rolling", "fixpoint"]
    with pytest.raises(ValueError):
        Kind("torus")


def test_kind_groupings_are_the_ones_the_modules_listed():
    # the tuples each module used to spell out (classify, certify, seeding, catalogue, group)
    settled = {"fixpoint", "cycle", "rolling", "backforth_stationary", "backforth_drifting"}
    assert {k for k in Kind if k.is_settled} == settled
    assert {k for k in Kind if k.is_periodic} == settled - {"fixpoint"}
    assert {k for k in Kind if k.is_irregular} == {"quasiperiodic", "chaotic"}
    assert {k for k in Kind if not k.is_attractor} == {"unresolved", "diverged"}
    assert {k for k in Kind if k.is_backforth} == {"backforth_stationary", "backforth_drifting"}
    assert {k for k in Kind if k.is_nonrolling} == {"fixpoint", "cycle"}


def test_an_attractor_given_a_kind_by_name_holds_the_enum_and_dumps_the_name():
    att = Attractor(kind="rolling", label="1:3", p=1, q=3, direction=-1, mean_velocity=-2.0, period=5.0,
                    amplitude=0.5, count=3, basin_fraction=0.5, basin_fraction_se=0.1, symmetry_class=0, state=[])
    assert att.kind is Kind.ROLLING
    assert json.loads(json.dumps(att.as_dict()))["kind"] == "rolling"


def test_stored_class_names_parse_back_to_themselves():
    stored = sorted({c for cell in SNAPSHOT["cells"] for c in cell["classes"] + cell["labels"]})
    names = stored + ["rolling 1:1 #2", "rolling 1:3 +", "rolling 1:3 - #3", "chaotic #12", "quasiperiodic -",
                      "backforth_stationary 0:7"]
    for name in names:
        assert AttractorClass.parse(name).name == name
    parsed = AttractorClass.parse("rolling 1:3 - #3")
    assert (parsed.kind, parsed.p, parsed.q, parsed.direction, parsed.rank) == (Kind.ROLLING, 1, 3, -1, 3)
    for bad in ("rolling 1:3 #1", "torus 1:1", "rolling 1:3 x", "rolling +1:3"):
        with pytest.raises(ValueError):
            AttractorClass.parse(bad)


def _att(kind, label=None, direction=0, v=0.0, symmetry_class=0, amplitude=0.5):
    p, q = (None, None) if label is None else map(int, label.split(":"))
    return Attractor(kind=kind, label=label, p=p, q=q, direction=direction, mean_velocity=v, period=1.0,
                     amplitude=amplitude, count=1, basin_fraction=0.1, basin_fraction_se=0.1,
                     symmetry_class=symmetry_class, state=[])


def test_registry_names_ranks_and_round_trips_through_the_store():
    folded = ClassRegistry(fold_mirror=True)
    # a mode and its mirror (one symmetry class), a slower second 1:1, a fixpoint (label 0:0 is not shown)
    cell = [_att("rolling", "1:1", 1, 3.0, 0), _att("rolling", "1:1", -1, -3.0, 0), _att("rolling", "1:1", 1, 1.0, 1),
            _att("fixpoint", "0:0", 0, 0.0, 2)]
    assert folded.assign(cell) == [0, 0, 1, 2]
    assert folded.names == ["rolling 1:1", "rolling 1:1 #2", "fixpoint"]
    again = ClassRegistry.from_dict(json.loads(json.dumps(folded.as_dict())))
    assert again == folded and again.as_dict() == folded.as_dict()
    assert set(folded.as_dict()) == {"fold_mirror", "names", "features"}  # the stored layout, unchanged

    signed = ClassRegistry(fold_mirror=False)
    assert signed.assign([_att("rolling", "1:3", 1, 2.0), _att("rolling", "1:3", -1, -2.0)]) == [0, 1]
    # a later tile: the same + mode matches by features; a + mode 2x faster opens "#2"
    assert signed.assign([_att("rolling", "1:3", 1, 2.01), _att("rolling", "1:3", 1, 4.0)]) == [0, 2]
    assert signed.names == ["rolling 1:3 +", "rolling 1:3 -", "rolling 1:3 + #2"]
    assert ClassRegistry.from_dict(signed.as_dict()) == signed


def _outcome(kind, v, amplitude=0.5):
    return Outcome(kind, Features("unsettled", mean_velocity=v, amplitude=amplitude), direction=int(np.sign(v)))


def test_grouping_tolerances_come_from_the_options():
    # quasi-periodic outcomes 4 % apart in <v_b> are one attractor at the default 5 %, two at 3 %
    kinds = np.array([Kind.QUASIPERIODIC, Kind.QUASIPERIODIC], dtype=object)
    keys = _keys(kinds, np.zeros(2, int), np.zeros(2, int), np.array([1, 1]))
    features = np.array([[2.0, 0.0, 0.5], [2.08, 0.0, 0.5]])  # <v_b>, period, amplitude
    rows = np.arange(2)
    clusters = _feature_clusters(kinds, keys, features, rows, GroupingOptions())
    assert [list(c) for c in clusters] == [[0, 1]]
    clusters = _feature_clusters(kinds, keys, features, rows, GroupingOptions(irregular_tol=0.03))
    assert [list(c) for c in clusters] == [[0], [1]]
    with pytest.raises(ParameterError):
        GroupingOptions(orbit_tol=0.0)


def test_irregular_mirror_twins_share_a_class():
    """A quasi-periodic or chaotic attractor and the one with ⟨v_b⟩ and direction
    reversed and the same amplitude are mirror twins; a different amplitude, another
    kind or the same direction is not."""
    model = get_model("barrel2")
    reps = [_outcome(Kind.QUASIPERIODIC, 0.275, 0.671), _outcome(Kind.QUASIPERIODIC, -0.272, 0.672),
            _outcome(Kind.CHAOTIC, -0.27, 0.671), _outcome(Kind.QUASIPERIODIC, -2.64, 0.679),
            _outcome(Kind.QUASIPERIODIC, 2.643, 0.80), _outcome(Kind.QUASIPERIODIC, 2.64, 0.679)]
    classes = symmetry_classes(model, reps)
    assert classes[0] == classes[1]  # twins
    assert classes[2] not in (classes[0], classes[1])  # another kind
    assert classes[3] == classes[5] != classes[4]  # twins; 18 % larger amplitude: not a twin
    assert len(set(classes)) == 4


def test_feature_clusters_split_by_key_in_order_of_first_appearance():
    """Rows group by (kind, p:q, direction) first, then by features; p and q count only for
    settled kinds (two unsettled rows with different recorded p are one key); clusters come in
    the order their first row appears, members in row order (the catalogue numbers attractors
    from it)."""
    R, F, Q = Kind.ROLLING, Kind.FIXPOINT, Kind.QUASIPERIODIC
    kinds = np.array([R, F, R, Q, R, Q, R, F], dtype=object)
    p = np.array([1, 0, 1, 5, -1, 7, 1, 0])
    q = np.array([3, 0, 3, 2, 3, 9, 1, 0])
    directions = np.array([1, 0, 1, 1, -1, 1, 1, 0])
    features = np.array([[2.0, 3.0, 0.4], [0, 0, 0], [2.01, 3.0, 0.4], [1.0, 0, 0.3], [-2.0, 3.0, 0.4],
                         [1.01, 0, 0.3], [5.0, 1.0, 0.4], [0, 0, 0]])
    clusters = _feature_clusters(kinds, _keys(kinds, p, q, directions), features, np.arange(8), GroupingOptions())
    # 1:3 + (rows 0, 2), the rest (1, 7), the torus (3, 5: unsettled, so its p:q is no key),
    # 1:3 - (4: the other direction), 1:1 + (6)
    assert [list(c) for c in clusters] == [[0, 2], [1, 7], [3, 5], [4], [6]]
    # a subset of rows keeps the subset's order
    clusters = _feature_clusters(kinds, _keys(kinds, p, q, directions), features, np.array([6, 4, 0]),
                                 GroupingOptions())
    assert [list(c) for c in clusters] == [[6], [4], [0]]
