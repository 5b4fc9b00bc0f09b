"""Trial metrics of the paper (Sec. IV): distances, contact RMSE, disengagements, energy.

All inputs are in the world frame G (z up) unless said otherwise; units SI. These are pure
numpy functions over recorded arrays so the same code scores a simulated or a real run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import wrap_angle


def _as_array(a: np.ndarray, name: str, tail: tuple[int, ...], min_len: int = 0) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1 + len(tail) or arr.shape[1:] != tail:
        raise InvalidInput(f"{name} must have shape (M, {', '.join(map(str, tail))})"
                           f" but has shape {arr.shape}")
    if arr.shape[0] < min_len:
        raise InvalidInput(f"{name} needs at least {min_len} samples, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} contains NaN or inf; drop invalid samples first")
    return arr


def translational_distance(positions_world: np.ndarray) -> float:
    """d = sum_m ||Δp_R^G||: path length of the rover frame R (m).

    Args:
        positions_world: (M, 3) or (M, 2) successive positions of R in G (m).
    """
    p = np.asarray(positions_world, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InvalidInput(f"positions_world must be (M, 2) or (M, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput("positions_world contains NaN or inf")
    if p.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def rotational_distance(yaws_rad: np.ndarray, wheel1_xy_rover_m: np.ndarray | tuple[float, float]
                        ) -> float:
    """d_rot = sum_m |Δψ_R^G| ||p_C1,xy^R||: arc length of wheel 1 due to yaw (m).

    The paper writes Δψ without a modulus; signed increments would cancel for a rover that
    turns left then right, so the absolute yaw increment (wrapped to [-pi, pi)) is summed.

    Args:
        yaws_rad: (M,) successive yaw of R in G (rad), any wrapping.
        wheel1_xy_rover_m: (2,) wheel-1 contact (x, y) in R (m), or (M, 2) per sample
            (then the mean of consecutive samples weights each increment).
    """
    psi = np.asarray(yaws_rad, dtype=float)
    if psi.ndim != 1 or not np.all(np.isfinite(psi)):
        raise InvalidInput(f"yaws_rad must be a finite (M,) array, got shape {psi.shape}")
    if psi.shape[0] < 2:
        return 0.0
    dpsi = np.abs(np.asarray(wrap_angle(np.diff(psi))))
    c = np.asarray(wheel1_xy_rover_m, dtype=float)
    if c.shape == (2,):
        radius = float(np.linalg.norm(c))
        return float(dpsi.sum() * radius)
    c = _as_array(c, "wheel1_xy_rover_m", (2,))
    if c.shape[0] != psi.shape[0]:
        raise InvalidInput("wheel1_xy_rover_m per sample must have as many rows as yaws_rad")
    r = np.linalg.norm(c, axis=1)
    return float((dpsi * 0.5 * (r[1:] + r[:-1])).sum())


def point_to_polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest point of a polyline (m).

    Args:
        points: (N, 3) query points.
        polyline: (P, 3) vertices, P >= 1 (a single vertex is a point).

    Returns:
        (N,) Euclidean distances to the closest point on any segment.
    """
    q = _as_array(points, "points", (3,))
    line = _as_array(polyline, "polyline", (3,), min_len=1)
    if line.shape[0] == 1:
        return np.linalg.norm(q - line[0], axis=1)
    a = line[:-1]
    ab = line[1:] - a
    ab2 = np.maximum((ab * ab).sum(axis=1), 1e-18)
    out = np.full(q.shape[0], np.inf)
    # Chunk over points to bound memory at (chunk, P) floats.
    chunk = max(1, 200_000 // max(1, a.shape[0]))
    for s in range(0, q.shape[0], chunk):
        qs = q[s:s + chunk, None, :]
        t = np.clip(((qs - a) * ab).sum(axis=2) / ab2, 0.0, 1.0)
        proj = a + t[..., None] * ab
        out[s:s + chunk] = np.linalg.norm(qs - proj, axis=2).min(axis=1)
    return out


def wheel_contact_rmse(planned_contacts: np.ndarray, executed_contacts: np.ndarray) -> float:
    """RMSE between executed and planned wheel contacts, all four wheels (m).

    Matching: each executed sample of wheel i is matched to the nearest point (3-D) of the
    planned contact track of the same wheel i, i.e. the polyline through the planned
    contacts of wheel i in path order. The RMSE pools all 4 x M residuals. Matching by
    nearest point rather than by time keeps the number independent of speed and stops.

    Args:
        planned_contacts: (P, 4, 3) planned contacts in G along the path (P >= 1).
        executed_contacts: (M, 4, 3) executed (truth) contacts in G (M >= 1).
    """
    plan = _as_array(planned_contacts, "planned_contacts", (4, 3), min_len=1)
    exe = _as_array(executed_contacts, "executed_contacts", (4, 3), min_len=1)
    sq = [point_to_polyline_distance(exe[:, i], plan[:, i]) ** 2 for i in range(4)]
    return float(np.sqrt(np.concatenate(sq).mean()))


def disengagement_rate_per_10m(failures: int, distance_m: float) -> float:
    """Failures per 10 m driven (paper IV-B); 0 failures over 0 m is 0, else distance > 0."""
    if failures < 0 or distance_m < 0:
        raise InvalidInput(f"failures ({failures}) and distance_m ({distance_m}) must be >= 0")
    if failures == 0:
        return 0.0
    if distance_m == 0:
        raise InvalidInput("disengagement rate is undefined for failures over 0 m driven")
    return 10.0 * failures / distance_m


def energy_efficiency_kj_per_m(energy_j: float, distance_m: float) -> float:
    """Eq. (2): η = (sum of joint electrical energy) / d, in kJ/m (0 when d = 0)."""
    if distance_m < 0 or not np.isfinite(energy_j):
        raise InvalidInput(f"need finite energy_j and distance_m >= 0, got {energy_j}, "
                           f"{distance_m}")
    if distance_m == 0:
        return 0.0
    return energy_j / 1000.0 / distance_m


def hotel_energy_kj(spec: RoverSpec, duration_s: float) -> float:
    """Hotel (computation and sensing) energy over the trial, kJ; excluded from eq. (2)."""
    if duration_s < 0:
        raise InvalidInput(f"duration_s must be >= 0, got {duration_s}")
    return spec.hotel_load_w * duration_s / 1000.0


@dataclass
class TrialMetrics:
    """Everything the paper scores a trial on; units in the names."""

    distance_m: float
    rot_distance_m: float
    rmse_wheel_contact_m: float | None
    failures: int
    recoveries: int
    raw_events: int
    disengagement_rate_per_10m: float | None  # None: failures over 0 m (undefined)
    energy_j: float
    energy_kj_per_m: float
    hotel_kj: float
    plan_time_s: float
    time_to_goal_s: float | None

    def to_dict(self) -> dict[str, float | int | None]:
        return asdict(self)


def compute_trial_metrics(
    spec: RoverSpec,
    t_s: np.ndarray,
    positions_world: np.ndarray,
    yaws_rad: np.ndarray,
    executed_contacts: np.ndarray | None,
    planned_contacts: np.ndarray | None,
    energy_j: float,
    failures: int,
    recoveries: int,
    raw_events: int,
    plan_time_s: float,
    completed: bool,
) -> TrialMetrics:
    """Score one trial from its recorded truth samples.

    Args:
        spec: The rover (wheel-1 footprint radius for d_rot, hotel load).
        t_s: (M,) sample times (s); time to goal is t_s[-1] - t_s[0] when completed.
        positions_world, yaws_rad: (M, 3) and (M,) truth pose samples of R in G.
        executed_contacts, planned_contacts: (M, 4, 3) and (P, 4, 3), or None for no RMSE.
        energy_j: Eq. (2) joint energy over the trial (J), from the EnergyMeter.
        failures, recoveries, raw_events: Disengagements, recovered events, all events.
        plan_time_s: Total planner wall time (s).
        completed: Whether the final goal was reached.
    """
    t = np.asarray(t_s, dtype=float)
    d = translational_distance(positions_world)
    d_rot = rotational_distance(yaws_rad, spec.footprint_array[0])
    rmse = None
    if executed_contacts is not None and planned_contacts is not None \
            and len(executed_contacts) and len(planned_contacts):
        rmse = wheel_contact_rmse(planned_contacts, executed_contacts)
    duration = float(t[-1] - t[0]) if t.size >= 2 else 0.0
    return TrialMetrics(
        distance_m=d,
        rot_distance_m=d_rot,
        rmse_wheel_contact_m=rmse,
        failures=int(failures),
        recoveries=int(recoveries),
        raw_events=int(raw_events),
        disengagement_rate_per_10m=disengagement_rate_per_10m(failures, d)
        if (failures == 0 or d > 0) else None,
        energy_j=float(energy_j),
        energy_kj_per_m=energy_efficiency_kj_per_m(energy_j, d),
        hotel_kj=hotel_energy_kj(spec, duration),
        plan_time_s=float(plan_time_s),
        time_to_goal_s=duration if completed else None,
    )
