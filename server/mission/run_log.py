"""MCAP run log of a mission (JSON-encoded channels, Foxglove schema names).

Channels (log time = simulated time, so the same seed writes the same messages):
  /rover/truth      foxglove.PoseInFrame   truth pose of R in G ("world")
  /rover/estimate   foxglove.PoseInFrame   localizer pose of R in G
  /plan             foxglove.PosesInFrame  each new plan's chassis poses
  /plan/full        europa.PlannedPath     each new plan, PlannedPath.to_dict()
  /lidar            foxglove.PointCloud    downsampled LiDAR returns in G (float32 x, y, z)
  /telemetry        europa.Telemetry       Telemetry.to_dict() without the plan
  /events           europa.FailureEvent    raw failure events
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from server.autonomy.errors import InvalidInput
from server.autonomy.path import PlannedPath
from server.autonomy.transforms import Pose

_OBJECT_SCHEMA = json.dumps({"type": "object"}).encode()
_CHANNELS = {
    "/rover/truth": "foxglove.PoseInFrame",
    "/rover/estimate": "foxglove.PoseInFrame",
    "/plan": "foxglove.PosesInFrame",
    "/plan/full": "europa.PlannedPath",
    "/lidar": "foxglove.PointCloud",
    "/telemetry": "europa.Telemetry",
    "/events": "europa.FailureEvent",
}


def _stamp(t_s: float) -> dict[str, int]:
    ns = int(round(t_s * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose_msg(p: Pose) -> dict[str, Any]:
    return {"position": {"x": p.x, "y": p.y, "z": p.z},
            "orientation": {"x": p.qx, "y": p.qy, "z": p.qz, "w": p.qw}}


class RunLog:
    """Writes one mission's MCAP file; use as a context manager or call close()."""

    def __init__(self, path: Path, max_lidar_points: int = 4000, seed: int = 0) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._fh = open(path, "wb")  # noqa: SIM115 (closed in close())
        self._w = Writer(self._fh)
        self._w.start(profile="", library="europa-nav")
        self._ids: dict[str, int] = {}
        for topic, schema in _CHANNELS.items():
            sid = self._w.register_schema(schema, "jsonschema", _OBJECT_SCHEMA)
            self._ids[topic] = self._w.register_channel(topic, "json", sid)
        self._seq = 0
        self.max_lidar_points = max_lidar_points
        self._rng = np.random.default_rng(seed)

    def _put(self, topic: str, t_s: float, msg: dict[str, Any]) -> None:
        ns = int(round(t_s * 1e9))
        self._seq += 1
        self._w.add_message(self._ids[topic], log_time=ns, publish_time=ns, sequence=self._seq,
                            data=json.dumps(msg, separators=(",", ":")).encode())

    def pose(self, t_s: float, truth: Pose, estimate: Pose) -> None:
        for topic, p in (("/rover/truth", truth), ("/rover/estimate", estimate)):
            self._put(topic, t_s, {"timestamp": _stamp(t_s), "frame_id": "world",
                                   "pose": _pose_msg(p)})

    def plan(self, t_s: float, path: PlannedPath) -> None:
        self._put("/plan", t_s, {"timestamp": _stamp(t_s), "frame_id": "world",
                                 "poses": [_pose_msg(pp.pose) for pp in path.poses]})
        self._put("/plan/full", t_s, path.to_dict())

    def lidar(self, t_s: float, points_world: np.ndarray) -> None:
        """Log a scan already transformed into G, randomly downsampled (seeded)."""
        pts = np.asarray(points_world, dtype=np.float32).reshape(-1, 3)
        if len(pts) > self.max_lidar_points:
            idx = np.sort(self._rng.choice(len(pts), self.max_lidar_points, replace=False))
            pts = pts[idx]
        self._put("/lidar", t_s, {
            "timestamp": _stamp(t_s), "frame_id": "world",
            "pose": _pose_msg(Pose(0.0, 0.0, 0.0)), "point_stride": 12,
            "fields": [{"name": n, "offset": 4 * i, "type": 7} for i, n in enumerate("xyz")],
            "data": base64.b64encode(np.ascontiguousarray(pts).tobytes()).decode(),
        })

    def telemetry(self, t_s: float, tele: dict[str, Any]) -> None:
        msg = dict(tele)
        msg.pop("new_plan", None)
        self._put("/telemetry", t_s, msg)

    def event(self, t_s: float, event: dict[str, Any]) -> None:
        self._put("/events", t_s, event)

    def close(self) -> None:
        if self._fh.closed:
            return
        self._w.finish()
        self._fh.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_run_log(path: Path) -> dict[str, list[tuple[float, dict[str, Any]]]]:
    """All messages by topic as (t_s, decoded JSON), in log order (for tests and figures)."""
    if not Path(path).is_file():
        raise InvalidInput(f"no run log at {path}: run a mission with out_dir first")
    out: dict[str, list[tuple[float, dict[str, Any]]]] = {}
    with open(path, "rb") as fh:
        for _schema, channel, message in make_reader(fh).iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append(
                (message.log_time / 1e9, json.loads(message.data)))
    return out
