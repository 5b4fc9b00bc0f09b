"""The seed protocol: evaluation and tuning seeds by a written rule, disjoint by construction."""

from __future__ import annotations

import hashlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.seeds import (
    TOP_BIT,
    protocol_seed,
    protocol_seeds,
    seed_kind,
    seeds_kind,
)


def test_the_rule_is_the_documented_hash() -> None:
    digest = hashlib.sha256(b"europa-nav evaluation seed|campaign/2021/site1|0").digest()
    assert protocol_seed("evaluation", "campaign/2021/site1", 0) == \
        int.from_bytes(digest[:4], "big") | TOP_BIT
    digest = hashlib.sha256(b"europa-nav tuning seed|bench x|3").digest()
    assert protocol_seed("tuning", "bench x", 3) == int.from_bytes(digest[:4], "big") & (TOP_BIT - 1)
    assert protocol_seeds("evaluation", "s", 3, first=2) == [
        protocol_seed("evaluation", "s", k) for k in (2, 3, 4)]


@given(st.text(min_size=1, max_size=40), st.integers(0, 10_000), st.text(min_size=1, max_size=40),
       st.integers(0, 10_000))
def test_evaluation_and_tuning_seeds_never_meet(s1: str, k1: int, s2: str, k2: int) -> None:
    ev, tune = protocol_seed("evaluation", s1, k1), protocol_seed("tuning", s2, k2)
    assert ev != tune
    assert seed_kind(ev) == "evaluation" and seed_kind(tune) == "tuning"
    assert 0 <= tune < TOP_BIT <= ev < 2**32


def test_the_hand_picked_seeds_of_earlier_sessions_are_tuning_seeds() -> None:
    assert seeds_kind(list(range(18))) == "tuning"
    ev = protocol_seeds("evaluation", "bench", 6)
    assert len(set(ev)) == 6 and seeds_kind(ev) == "evaluation"
    assert seeds_kind([0, ev[0]]) == "mixed" and seeds_kind([]) == "none"


@pytest.mark.parametrize("args, needle", [
    (("handpicked", "s", 0), "seed kind"),
    (("evaluation", "", 0), "stream needs a name"),
    (("evaluation", "s", -1), "index must be an integer >= 0"),
    (("evaluation", "s", 1.5), "index must be an integer >= 0"),
])
def test_bad_arguments_are_refused(args: tuple, needle: str) -> None:
    with pytest.raises(InvalidInput, match=needle):
        protocol_seed(*args)


def test_seed_kind_refuses_what_is_not_a_uint32() -> None:
    with pytest.raises(InvalidInput, match="uint32"):
        seed_kind(2**32)
    with pytest.raises(InvalidInput, match="uint32"):
        seed_kind(-1)
