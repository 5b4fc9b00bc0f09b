"""Ray gives the same per-trial results as the local pool for the same seeds."""

from __future__ import annotations

import pytest

from server.autonomy.errors import InvalidInput
from server.campaign.pool_backend import PoolBackend
from server.campaign.ray_backend import RayBackend
from server.campaign.runner import run_campaign
from server.campaign.spec import parse_spec
from server.campaign.store import CampaignStore
from tests.campaign import trial_fns
from tests.campaign.ray_head import local_ray_head

SPEC = parse_spec(
    {
        "name": "ray3",
        "seed": 11,
        "sites": [{"name": "a", "site_id": 2}],
        "cells": [
            {"site": "a", "modes": 2, "trials": 2},
            {"site": "a", "map": "local", "recovery": False, "trials": 1},
        ],
    }
)


def _by_id(out) -> dict[str, tuple[str, dict | None]]:
    with CampaignStore(out) as store:
        return {
            r.trial.trial_id: (
                r.state,
                None if r.result is None else {k: v for k, v in r.result.items() if k != "pid"},
            )
            for r in store.records()
        }


def test_ray_matches_the_pool_and_isolates_crashes(tmp_path) -> None:
    pool = run_campaign(SPEC, tmp_path / "pool", trial_fns.random_walk_trial, PoolBackend(2),
                        progress=False)
    assert (pool.ran, pool.errors) == (3, 0)
    with local_ray_head() as address:
        ray = run_campaign(SPEC, tmp_path / "ray", trial_fns.random_walk_trial,
                           RayBackend(address), progress=False)
        assert (ray.ran, ray.errors) == (3, 0)
        assert {r.backend for r in ray.records} == {"ray"}
        # a trial process that segfaults on a Ray node is an error record, not a lost campaign
        crash = run_campaign(SPEC, tmp_path / "crash", trial_fns.segfault_trial,
                             RayBackend(address), progress=False)
    assert _by_id(tmp_path / "ray") == _by_id(tmp_path / "pool")
    assert len(_by_id(tmp_path / "pool")) == 3
    assert crash.ran == 3 and crash.errors == 2  # replicate 0 of both cells
    assert all("signal 11" in (r.error or "") for r in crash.records if r.state == "error")


def test_ray_backend_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidInput, match="ray-address"):
        RayBackend("")
    with pytest.raises(InvalidInput, match="start method"):
        RayBackend("127.0.0.1:1", start_method="fork")
