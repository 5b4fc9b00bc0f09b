import numpy as np

from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.keyframe_clouds import KeyframeClouds
from server.autonomy.localization.loop_closure import TARGET_CACHE, LoopCloser


def _clouds(n: int) -> KeyframeClouds:
    rng = np.random.default_rng(0)
    store = KeyframeClouds(keep_recent=n, spacing_m=1.0)
    pos = np.zeros((n, 3))
    for k in range(n):
        store.add(k, rng.uniform(-5.0, 5.0, (300, 3)), pos[: k + 1])
    return store


def test_the_target_cache_stays_bounded() -> None:
    loops = LoopCloser(SlamConfig())
    store = _clouds(40)
    for k in range(40):
        loops.target(k, store)
    assert len(loops._targets) == TARGET_CACHE
    assert list(loops._targets) == list(range(40 - TARGET_CACHE, 40))
    loops.target(30, store)  # a hit moves to the back
    assert list(loops._targets)[-1] == 30


def test_a_revisit_closes_a_loop_to_the_right_keyframe() -> None:
    cfg = SlamConfig()
    rng = np.random.default_rng(1)
    scene = np.column_stack([rng.uniform(-8, 8, (4000, 2)), rng.uniform(-0.3, 0.3, 4000)])
    scene[:, 2] += 0.3 * np.sin(scene[:, 0]) * np.cos(0.7 * scene[:, 1])
    n = cfg.loop_min_separation + 6
    # Keyframes 0..n-1 along x, then the last one back at keyframe 2's place.
    pos = np.column_stack([np.arange(n) * 0.5, np.zeros(n), np.zeros(n)])
    pos[-1] = pos[2]
    store = KeyframeClouds(keep_recent=100, spacing_m=1.0)
    poses = []
    for k in range(n):
        t = np.eye(4)
        t[:3, 3] = pos[k]
        poses.append(t)
        store.add(k, scene - pos[k], pos[: k + 1])
    loop = LoopCloser(cfg).try_close(n - 1, pos, lambda k: poses[k], store)
    assert loop is not None
    j, j_from_key, fitness, _ = loop
    assert j == 2 and fitness > 0.9
    assert np.allclose(j_from_key[:3, 3], 0.0, atol=0.02)
