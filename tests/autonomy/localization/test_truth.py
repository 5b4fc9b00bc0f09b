import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization import Localizer, LocalizerHealth, TruthLocalizer
from server.autonomy.rover_io import GroundTruth, SensorFrame
from server.autonomy.transforms import Pose


def test_truth_localizer_passes_pose_through_in_every_form() -> None:
    pose = Pose.from_xyz_rpy(1.0, 2.0, 0.5, 0.1, -0.05, 1.2)
    gt = GroundTruth(t_s=3.0, world_from_rover=pose, contacts_world=np.zeros((4, 3)),
                     in_contact=np.ones(4, bool))
    for truth in (gt, pose, pose.matrix()):
        loc = TruthLocalizer(lambda t=truth: t)
        assert isinstance(loc, Localizer)
        st = loc.update(SensorFrame(t_s=3.0))
        assert st.health is LocalizerHealth.OK
        assert np.allclose(st.world_from_rover.matrix(), pose.matrix(), atol=1e-9)
        assert st.t_s == 3.0 and st.fitness == 1.0 and st.inlier_rmse_m == 0.0
        assert loc.local_map() is None
        assert st.to_dict()["health"] == "ok"


def test_truth_localizer_rejects_bad_truth() -> None:
    with pytest.raises(InvalidInput, match="callable"):
        TruthLocalizer(42)  # type: ignore[arg-type]
    loc = TruthLocalizer(lambda: np.eye(3))
    with pytest.raises(InvalidInput, match="4x4"):
        loc.update(SensorFrame(t_s=0.0))
