"""Attractor classes with one identity over a whole sweep.

A catalogue names attractors per parameter point; a sweep needs names that
mean the same in every cell or tile. Attractors are matched by *mode family*:
kind and p:q label (``rolling 1:1``, ``cycle 0:1``, ``fixpoint``, ...), the
only identity that persists across a phase diagram, where ⟨v_b⟩, period and
orbit all move with the parameters.

- Phase diagrams fold mirror images together (`fold_mirror=True`: the left
  and right 1:1 modes are one class, as n_r counts them); two genuinely
  different attractors of one family in one cell are told apart by rank,
  the faster (larger |⟨v_b⟩|, then amplitude) first: ``rolling 1:1``,
  ``rolling 1:1 #2``.
- Basin maps keep the direction (``rolling 1:1 +``, ``rolling 1:1 -``) and
  match within a family by features (⟨v_b⟩, period, amplitude to 2 %), since
  the parameters are the same everywhere; an attractor that matches no known
  class of its family opens the next ``#k``.

The registry numbers classes in order of first appearance; the order of
tiles is fixed, so the numbering is deterministic and a resumed job rebuilds
the same registry from what it stored.
"""

from __future__ import annotations

import dataclasses

from ..attractors import Attractor

NO_CLASS = -1
FEATURE_TOL = 0.02


def family(att: Attractor, *, fold_mirror: bool) -> str:
    """``kind`` or ``kind p:q``, with the direction sign unless mirror images are folded."""
    name = att.kind if att.label is None or att.kind == "fixpoint" else f"{att.kind} {att.label}"
    if not fold_mirror and att.direction != 0:
        name += " +" if att.direction > 0 else " -"
    return name


def _speed_key(att: Attractor):
    return (-abs(att.mean_velocity or 0.0), -(att.amplitude or 0.0))


def _close(x, y) -> bool:
    if x is None or y is None:
        return x is None and y is None
    return abs(x - y) <= FEATURE_TOL * max(1.0, abs(x), abs(y))


@dataclasses.dataclass
class ClassRegistry:
    """Class names (index = class id) and, for feature matching, one representative each."""

    fold_mirror: bool
    names: list[str] = dataclasses.field(default_factory=list)
    features: list[list] = dataclasses.field(default_factory=list)  # [mean_velocity, period, amplitude]

    def _id(self, name: str, features) -> int:
        if name not in self.names:
            self.names.append(name)
            self.features.append(features)
        return self.names.index(name)

    def assign(self, attractors: list[Attractor]) -> list[int]:
        """The class id of each attractor of one cell (mirror twins share one if folded)."""
        ids = [NO_CLASS] * len(attractors)
        by_family: dict[str, list[int]] = {}
        for i, att in enumerate(attractors):
            by_family.setdefault(family(att, fold_mirror=self.fold_mirror), []).append(i)
        for fam, members in by_family.items():
            if self.fold_mirror:
                # one rank per symmetry class (a mode and its mirror image share one)
                reps = {}
                for i in members:
                    reps.setdefault(attractors[i].symmetry_class, i)
                ranked = sorted(reps, key=lambda k: (_speed_key(attractors[reps[k]]), k))
                for rank, sym in enumerate(ranked):
                    name = fam if rank == 0 else f"{fam} #{rank + 1}"
                    rep = attractors[reps[sym]]
                    cid = self._id(name, [rep.mean_velocity, rep.period, rep.amplitude])
                    for i in members:
                        if attractors[i].symmetry_class == sym:
                            ids[i] = cid
            else:
                for i in sorted(members, key=lambda i: (_speed_key(attractors[i]), i)):
                    ids[i] = self._match(fam, attractors[i], taken={ids[j] for j in members})
        return ids

    def _match(self, fam: str, att: Attractor, taken: set[int]) -> int:
        feats = [att.mean_velocity, att.period, att.amplitude]
        candidates = [k for k, n in enumerate(self.names) if (n == fam or n.startswith(fam + " #")) and k not in taken]
        for k in candidates:
            if all(_close(x, y) for x, y in zip(self.features[k], feats)):
                return k
        count = sum(1 for n in self.names if n == fam or n.startswith(fam + " #"))
        return self._id(fam if count == 0 else f"{fam} #{count + 1}", feats)

    def as_dict(self) -> dict:
        return {"fold_mirror": self.fold_mirror, "names": list(self.names), "features": self.features}

    @classmethod
    def from_dict(cls, data: dict) -> ClassRegistry:
        return cls(data["fold_mirror"], list(data["names"]), [list(f) for f in data["features"]])


def kind_of(name: str) -> str:
    """The attractor kind a class name starts with."""
    return name.split(" ")[0]
