"""The IMU's mounting from a bag's tf tree (formats.bag_frames): chains composed in either direction, a
moving transform elsewhere in the tree ignored, a moving IMU mounting refused. Expected rotations are
built here with scipy from the transforms written."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_rosbag import TS2, _header

from boresight.errors import InputError
from boresight.formats.bag_frames import body_rotation, collect_transforms

T = TS2.types


def _tf(parent, child, rot):
    q = rot.as_quat()
    tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=3.0),
                                          rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    return T["geometry_msgs/msg/TransformStamped"](header=_header(TS2, 10**9, parent), child_frame_id=child,
                                                   transform=tr)


def _msg(*transforms):
    return T["tf2_msgs/msg/TFMessage"](transforms=list(transforms))


A = Rotation.from_euler("x", 90, degrees=True)
B = Rotation.from_euler("zy", [30, -5], degrees=True)


def test_a_chain_with_an_edge_written_child_to_parent():
    # base_link -> mount (A), and imu_link -> mount written the other way round (B maps mount into imu_link)
    edges = collect_transforms([("/tf_static", _msg(_tf("base_link", "mount", A), _tf("imu_link", "mount", B)))], "b")
    R, note = body_rotation(edges, "base_link", "imu_link")
    expected = A * B.inv()  # v_base = A v_mount, v_mount = B^-1 v_imu
    assert (R.inv() * expected).magnitude() < 1e-12
    assert "base_link -> mount -> imu_link" in note and "/tf_static" in note
    # a vector along imu x lands where the written rotations put it
    np.testing.assert_allclose(R.apply([1, 0, 0]), A.apply(B.inv().apply([1, 0, 0])), atol=1e-12)


def test_moving_transforms_elsewhere_are_ignored_and_a_moving_mounting_refused():
    odom = [("/tf", _msg(_tf("odom", "base_link", Rotation.from_euler("z", yaw, degrees=True)))) for yaw in (0, 20, 40)]
    static = [("/tf_static", _msg(_tf("base_link", "imu_link", A)))]
    R, _ = body_rotation(collect_transforms(odom + static, "b"), "base_link", "imu_link")
    assert (R.inv() * A).magnitude() < 1e-12
    wobble = [("/tf", _msg(_tf("base_link", "imu_link", A * Rotation.from_euler("x", d, degrees=True))))
              for d in (0, 0.004, 0.05)]
    with pytest.raises(InputError, match=r"base_link -> imu_link turns by 0.05 deg .* not a rigid mounting"):
        body_rotation(collect_transforms(wobble, "b"), "base_link", "imu_link", "b")
    # the same transform on /tf_static wins over /tf
    R, note = body_rotation(collect_transforms(wobble + static, "b"), "base_link", "imu_link")
    assert (R.inv() * A).magnitude() < 1e-12 and "(/tf_static;" in note


def test_no_transform_needed_or_found():
    edges = collect_transforms([("/tf_static", _msg(_tf("base_link", "cam", A)))], "b")
    assert body_rotation(edges, "base_link", "base_link")[0] is None
    R, note = body_rotation(edges, "base_link", "imu_link")
    assert R is None and note.startswith("no transform from 'base_link' to the IMU frame 'imu_link'")
    assert "empty header.frame_id" in body_rotation(edges, "base_link", "")[1]
    bad = _tf("base_link", "imu_link", A)
    bad.transform.rotation.w = 3.0
    with pytest.raises(InputError, match="not a unit quaternion"):
        collect_transforms([("/tf_static", _msg(bad))], "b")
