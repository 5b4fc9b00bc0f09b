"""The seed protocol: evaluation seeds and tuning seeds, disjoint by a written rule.

Every seeded run of this project is either *tuning* (used while developing or fixing the
code: a failure looked at, a threshold chosen) or *evaluation* (a number that is reported).
The two sets never meet, and neither is picked by hand:

- evaluation seed ``k`` of a stream: the first 4 bytes (big-endian) of
  ``sha256("europa-nav evaluation seed|<stream>|<k>")``, with the top bit set;
- tuning seed ``k`` of a stream: the same with the phrase ``"europa-nav tuning seed"`` and
  the top bit cleared.

So an evaluation seed is always >= 2**31 and a tuning seed always < 2**31: the sets are
disjoint by construction, and ``seed_kind(seed)`` tells which one a stored seed is. The
small seeds the sessions before this rule used by hand (0-17 on the benchmarks) are
< 2**31, so they count as tuning seeds: a number measured on them is a tuning number.

A *stream* names what the seeds are for, e.g. ``"campaign table1/2021/site2"`` or
``"bench mission-recovery/site3"``, so two experiments do not share seeds by accident
(the campaigns derive their streams in ``server.campaign.trials``). Seeds are uint32
(numpy and OMPL take them).
"""

from __future__ import annotations

import hashlib
from typing import Literal

from server.autonomy.errors import InvalidInput

SeedKind = Literal["evaluation", "tuning"]
SEED_KINDS: tuple[SeedKind, ...] = ("evaluation", "tuning")
"""The two kinds; "evaluation" first (the default of specs and benchmarks that report)."""

PHRASES: dict[SeedKind, str] = {
    "evaluation": "europa-nav evaluation seed",
    "tuning": "europa-nav tuning seed",
}
"""The fixed phrase hashed with the stream and index, per kind."""

TOP_BIT = 1 << 31
"""Set in every evaluation seed, clear in every tuning seed."""


def protocol_seed(kind: SeedKind, stream: str, index: int) -> int:
    """Seed ``index`` (>= 0) of ``stream`` of the given kind (uint32; see module docstring).

    Raises:
        InvalidInput: an unknown kind, an empty stream or a negative index.
    """
    if kind not in PHRASES:
        raise InvalidInput(f"seed kind must be one of {SEED_KINDS}, got {kind!r}")
    if not stream:
        raise InvalidInput("a seed stream needs a name (what the seeds are for)")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise InvalidInput(f"seed index must be an integer >= 0, got {index!r}")
    digest = hashlib.sha256(f"{PHRASES[kind]}|{stream}|{index}".encode()).digest()
    raw = int.from_bytes(digest[:4], "big")
    return raw | TOP_BIT if kind == "evaluation" else raw & (TOP_BIT - 1)


def protocol_seeds(kind: SeedKind, stream: str, count: int, first: int = 0) -> list[int]:
    """Seeds ``first`` .. ``first + count - 1`` of ``stream`` (see ``protocol_seed``)."""
    if count < 0:
        raise InvalidInput(f"seed count must be >= 0, got {count}")
    return [protocol_seed(kind, stream, first + i) for i in range(count)]


def seed_kind(seed: int) -> SeedKind:
    """Which set a uint32 seed belongs to: "evaluation" (top bit set) or "tuning"."""
    if not 0 <= int(seed) < 1 << 32:
        raise InvalidInput(f"seeds are uint32 (0 <= seed < 2**32), got {seed}")
    return "evaluation" if int(seed) & TOP_BIT else "tuning"


def seeds_kind(seeds: list[int] | tuple[int, ...]) -> str:
    """"evaluation" or "tuning" when all seeds are of one kind, "mixed" otherwise
    ("none" for no seed)."""
    kinds = {seed_kind(s) for s in seeds}
    if not kinds:
        return "none"
    return kinds.pop() if len(kinds) == 1 else "mixed"
