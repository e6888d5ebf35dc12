"""Attractor classes with one identity over a whole sweep.

A catalogue names attractors per parameter point; a sweep needs names that
mean the same in every cell or tile. Attractors are matched by *mode family*:
kind and p:q label (``rolling 1:1``, ``cycle 0:1``, ``fixpoint``, ...), the
only identity that persists across a phase diagram, where ⟨v_b⟩, period and
orbit all move with the parameters. A class is an `AttractorClass` record
(kind, p, q, direction, rank); its name is derived from it, and only a
stored dataset's or registry's names are ever parsed back (`AttractorClass.parse`).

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

from ..attractors import Attractor, Kind

NO_CLASS = -1
FEATURE_TOL = 0.02


@dataclasses.dataclass(frozen=True)
class AttractorClass:
    """The identity of one class of a sweep, as data: its `kind`, its p:q (`p`,
    `q`; None for a fixpoint and for kinds without one), its `direction` (+1,
    −1; 0 where mirror images are folded or the motion has none) and its
    `rank` within the family (1 for the first class of a family, k for the
    k-th). `name` is how datasets store it (``rolling 1:1``, ``rolling 1:1 #2``,
    ``rolling 1:3 +``, ``fixpoint``); `parse` reads a stored name back."""

    kind: Kind
    p: int | None = None
    q: int | None = None
    direction: int = 0
    rank: int = 1

    def __post_init__(self):
        object.__setattr__(self, "kind", Kind(self.kind))

    @classmethod
    def family_of(cls, att: Attractor, *, fold_mirror: bool) -> AttractorClass:
        """The first class (rank 1) of the family `att` belongs to: kind and p:q, with
        the direction unless mirror images are folded."""
        labelled = att.label is not None and att.kind is not Kind.FIXPOINT
        return cls(att.kind, att.p if labelled else None, att.q if labelled else None,
                   0 if fold_mirror else int(att.direction))

    @property
    def family(self) -> AttractorClass:
        """This class's family, as its rank-1 class."""
        return dataclasses.replace(self, rank=1)

    def ranked(self, rank: int) -> AttractorClass:
        return dataclasses.replace(self, rank=rank)

    @property
    def label(self) -> str | None:
        return None if self.p is None else f"{self.p}:{self.q}"

    @property
    def detail(self) -> str:
        """The name after the kind: ``1:1``, ``1:1 #2``, ``1:3 +``, or empty."""
        parts = [] if self.label is None else [self.label]
        if self.direction:
            parts.append("+" if self.direction > 0 else "-")
        if self.rank > 1:
            parts.append(f"#{self.rank}")
        return " ".join(parts)

    @property
    def name(self) -> str:
        return f"{self.kind} {self.detail}" if self.detail else str(self.kind)

    @classmethod
    def parse(cls, name: str) -> AttractorClass:
        """The class a stored name (`name`) stands for; a `ValueError` if it is not one."""
        kind, *rest = str(name).split(" ")
        p = q = None
        direction, rank = 0, 1
        if rest and ":" in rest[0]:
            p, q = (int(v) for v in rest.pop(0).split(":"))
        if rest and rest[0] in ("+", "-"):
            direction = 1 if rest.pop(0) == "+" else -1
        if rest and rest[0].startswith("#"):
            rank = int(rest.pop(0)[1:])
        if rest:
            raise ValueError(f"{name!r} is not an attractor class name")
        parsed = cls(Kind(kind), p, q, direction, rank)
        if parsed.name != name:
            raise ValueError(f"{name!r} is not an attractor class name (it reads as {parsed.name!r})")
        return parsed


def _speed_key(att: Attractor):
    return (-abs(att.mean_velocity or 0.0), -(att.amplitude or 0.0))


def _close(x, y) -> bool:
    if x is None or y is None:
        return x is None and y is None
    return abs(x - y) <= FEATURE_TOL * max(1.0, abs(x), abs(y))


@dataclasses.dataclass
class ClassRegistry:
    """The classes found so far (index = class id) and, for feature matching, one representative each."""

    fold_mirror: bool
    classes: list[AttractorClass] = dataclasses.field(default_factory=list)
    features: list[list] = dataclasses.field(default_factory=list)  # [mean_velocity, period, amplitude]

    @property
    def names(self) -> list[str]:
        """The classes' names, as datasets store them (the class coordinate)."""
        return [c.name for c in self.classes]

    def _id(self, cls: AttractorClass, features) -> int:
        if cls not in self.classes:
            self.classes.append(cls)
            self.features.append(features)
        return self.classes.index(cls)

    def assign(self, attractors: list[Attractor]) -> list[int]:
        """The class id of each attractor of one cell (mirror twins share one if folded)."""
        ids = [NO_CLASS] * len(attractors)
        by_family: dict[AttractorClass, list[int]] = {}
        for i, att in enumerate(attractors):
            by_family.setdefault(AttractorClass.family_of(att, fold_mirror=self.fold_mirror), []).append(i)
        for fam, members in by_family.items():
            if self.fold_mirror:
                # one rank per symmetry class (a mode and its mirror image share one)
                reps = {}
                for i in members:
                    reps.setdefault(attractors[i].symmetry_class, i)
                ranked = sorted(reps, key=lambda k: (_speed_key(attractors[reps[k]]), k))
                for rank, sym in enumerate(ranked, start=1):
                    rep = attractors[reps[sym]]
                    cid = self._id(fam.ranked(rank), [rep.mean_velocity, rep.period, rep.amplitude])
                    for i in members:
                        if attractors[i].symmetry_class == sym:
                            ids[i] = cid
            else:
                for i in sorted(members, key=lambda i: (_speed_key(attractors[i]), i)):
                    ids[i] = self._match(fam, attractors[i], taken={ids[j] for j in members})
        return ids

    def _match(self, fam: AttractorClass, att: Attractor, taken: set[int]) -> int:
        feats = [att.mean_velocity, att.period, att.amplitude]
        in_family = [k for k, c in enumerate(self.classes) if c.family == fam]
        for k in in_family:
            if k not in taken and all(_close(x, y) for x, y in zip(self.features[k], feats)):
                return k
        return self._id(fam.ranked(len(in_family) + 1), feats)

    def as_dict(self) -> dict:
        """What the store keeps (as it always has: the names, not the records)."""
        return {"fold_mirror": self.fold_mirror, "names": self.names, "features": self.features}

    @classmethod
    def from_dict(cls, data: dict) -> ClassRegistry:
        return cls(data["fold_mirror"], [AttractorClass.parse(n) for n in data["names"]],
                   [list(f) for f in data["features"]])
