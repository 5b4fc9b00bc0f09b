"""Stratified sampling of short straight motions over a site's hazard classes.

Each stratum is one of ``hazards.HAZARD_CLASSES``; the K samples are shared out evenly over
the strata the site has (the remainder to the first ones, in class order), so rare hazards
(an overhang, a fragile patch) get as many samples as the flat ground. A sample aims at a
random node of its stratum: a random heading, a length in ``LENGTH_RANGE_M``, and the node at
a random fraction along the motion and a random lateral offset within the footprint, so a
wheel or the chassis crosses it. Its class in the report is what its swept footprint really
covers (``motion_hazards``), which may differ from the stratum aimed at.

Every draw comes from one ``numpy`` generator seeded with the given seed (a protocol seed,
``server.autonomy.seeds``). Frames: G; metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec
from server.campaign.conservatism.hazards import HAZARD_CLASSES, HazardMap, motion_hazards

LENGTH_RANGE_M = (0.5, 1.5)
"""Motion lengths (m), as the planner's motions between samples."""
EDGE_MARGIN_M = 2.5
"""Motions keep this far from the site's edges (m): the map ends, and the crop around a
physics run must hold terrain."""
LATERAL_M = 0.6
"""The aimed node lies up to this far (m) either side of the motion's line (wheels at 0.45)."""
MAX_TRIES = 50
"""Draws per sample before its stratum counts as unreachable."""


@dataclass(frozen=True)
class MotionSample:
    """One sampled motion.

    Attributes:
        index: Sample number (0..K-1), in sampling order.
        stratum: Hazard class the sample aimed at.
        start_xy, end_xy: The motion's ends in G (m); the rover faces the end.
        hazards: Classes the swept footprint covers (class -> bool).
        hazard: The first of those in ``HAZARD_CLASSES`` order (the report's class).
    """

    index: int
    stratum: str
    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    hazards: dict[str, bool]
    hazard: str

    @property
    def heading_rad(self) -> float:
        return math.atan2(self.end_xy[1] - self.start_xy[1], self.end_xy[0] - self.start_xy[0])

    @property
    def length_m(self) -> float:
        return math.hypot(self.end_xy[0] - self.start_xy[0], self.end_xy[1] - self.start_xy[1])

    def to_dict(self) -> dict[str, object]:
        return {"index": self.index, "stratum": self.stratum, "start_xy": list(self.start_xy),
                "end_xy": list(self.end_xy), "hazards": dict(self.hazards), "hazard": self.hazard}

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> MotionSample:
        s, e = d["start_xy"], d["end_xy"]
        return cls(int(d["index"]), str(d["stratum"]), (float(s[0]), float(s[1])),  # type: ignore[index,call-overload]
                   (float(e[0]), float(e[1])), dict(d["hazards"]), str(d["hazard"]))  # type: ignore[index,call-overload]


def allocate(k: int, strata: list[str]) -> dict[str, int]:
    """Samples per stratum: ``k`` shared evenly, the remainder to the first strata."""
    if not strata:
        raise InvalidInput("no hazard class has a node on this site: nothing to sample")
    base, extra = divmod(k, len(strata))
    return {s: base + (1 if i < extra else 0) for i, s in enumerate(strata)}


def stratified_samples(hmap: HazardMap, spec: RoverSpec, k: int, seed: int) -> list[MotionSample]:
    """``k`` motions over the strata the site holds (module docstring).

    Raises:
        InvalidInput: ``k`` < 1, or the site is too small for the edge margin.
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InvalidInput(f"--samples must be an integer >= 1, got {k!r}")
    lo, hi = EDGE_MARGIN_M, hmap.size_m - EDGE_MARGIN_M
    if hi - lo < LENGTH_RANGE_M[1]:
        raise InvalidInput(f"a {hmap.size_m:g} m site is too small for motions {EDGE_MARGIN_M:g} m "
                           "clear of its edges: use a site of at least 8 m")
    rng = np.random.default_rng(seed)
    res = hmap.resolution_m
    nx, ny = hmap.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    interior = (ii * res >= lo) & (ii * res <= hi) & (jj * res >= lo) & (jj * res <= hi)
    nodes = {c: np.flatnonzero((hmap.mask(c) & interior).ravel()) for c in HAZARD_CLASSES}
    strata = [c for c in HAZARD_CLASSES if nodes[c].size]
    out: list[MotionSample] = []
    for stratum, count in allocate(k, strata).items():
        cand = nodes[stratum]
        for _ in range(count):
            for _try in range(MAX_TRIES):
                node = int(cand[rng.integers(cand.size)])
                target = np.array([node // ny, node % ny], dtype=float) * res
                heading = rng.uniform(-math.pi, math.pi)
                length = rng.uniform(*LENGTH_RANGE_M)
                frac, lateral = rng.uniform(0.0, 1.0), rng.uniform(-LATERAL_M, LATERAL_M)
                u = np.array([math.cos(heading), math.sin(heading)])
                n = np.array([-u[1], u[0]])
                p0 = target - frac * length * u - lateral * n
                p1 = p0 + length * u
                if np.all((np.minimum(p0, p1) >= lo) & (np.maximum(p0, p1) <= hi)):
                    break
            else:
                raise InvalidInput(f"could not place a motion on a {stratum!r} node {MAX_TRIES} times; "
                                   "use a larger site")
            s, e = (round(float(p0[0]), 4), round(float(p0[1]), 4)), (round(float(p1[0]), 4), round(float(p1[1]), 4))
            mh = motion_hazards(hmap, spec, s, e)
            out.append(MotionSample(len(out), stratum, s, e, mh.flags, mh.primary))
    return out
