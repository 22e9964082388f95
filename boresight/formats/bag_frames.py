"""The IMU's mounting in the body frame, from a bag's ``/tf_static`` and ``/tf`` (``import-rosbag
--body-frame``).

A ``geometry_msgs/TransformStamped`` with ``header.frame_id = parent`` and ``child_frame_id = child``
holds the rotation ``R_parent_child`` that maps child vectors into the parent (``v_parent = R @
v_child``; REP-105/tf2). The IMU's orientation ``R_world_imu`` (the Imu message's ``header.frame_id``
is the imu frame) then gives the body's: ``R_world_body = R_world_imu @ R_body_imu.T``, where
``R_body_imu`` is composed along the tree's path from the body frame to the imu frame (either
direction of each edge). Transforms on ``/tf_static`` are taken as they are; one on ``/tf`` that the path
uses must not move during the recording (a mounting is rigid): one that turns by more than
``TF_MAX_MOTION_DEG`` is an ``InputError`` (a moving transform elsewhere in the tree, odom -> base_link, is
ignored). Translations are not used (the camera's position comes from its own RTK survey).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, quoted

__all__ = ["TF_MAX_MOTION_DEG", "TF_TOPICS", "TF_TYPES", "body_rotation", "collect_transforms"]

TF_TOPICS = ("/tf_static", "/tf")
#: tf2's message, and ROS 1's older tf one (the same fields)
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
#: largest rotation (deg) a transform on /tf may show between its messages and still be a mounting
TF_MAX_MOTION_DEG = 0.01


def collect_transforms(messages, bag) -> dict:
    """``messages``: iterable of (topic, TFMessage) -> ``{(parent, child): (xyzw quaternion, topic, turn_deg)}``
    (``turn_deg``: the largest rotation of a /tf transform from its first message, 0 on /tf_static).
    /tf_static wins over /tf. A transform that moves (odom -> base_link) is only refused when the IMU's
    path uses it (:func:`body_rotation`)."""
    from scipy.spatial.transform import Rotation
    edges, first = {}, {}
    for topic, msg in messages:
        for tr in msg.transforms:
            key = (str(tr.header.frame_id).lstrip("/"), str(tr.child_frame_id).lstrip("/"))
            r = tr.transform.rotation
            q = np.array([r.x, r.y, r.z, r.w], dtype=float)
            if not np.isfinite(q).all() or abs(np.linalg.norm(q) - 1.0) > 0.01:
                raise InputError(f"transform {key[0]} -> {key[1]}: rotation of norm {np.linalg.norm(q):.4g} is not a "
                                 "unit quaternion", file=bag, field=topic)
            if topic != "/tf":
                edges[key] = (q, topic, 0.0)
            elif edges.get(key, (None, ""))[1] != "/tf_static":
                first.setdefault(key, q)
                turn = float(np.degrees((Rotation.from_quat(first[key]).inv() * Rotation.from_quat(q)).magnitude()))
                edges[key] = (first[key], topic, max(turn, edges.get(key, (None, "", 0.0))[2]))
    return edges


def _path(edges, start, goal):
    """Breadth-first path of (parent, child, forward) edges from ``start`` to ``goal``, or None."""
    nbrs = {}
    for (p, c) in edges:
        nbrs.setdefault(p, []).append((c, (p, c), True))
        nbrs.setdefault(c, []).append((p, (p, c), False))
    seen, queue = {start: []}, [start]
    while queue:
        node = queue.pop(0)
        if node == goal:
            return seen[node]
        for nxt, key, fwd in nbrs.get(node, []):
            if nxt not in seen:
                seen[nxt] = seen[node] + [(key, fwd)]
                queue.append(nxt)
    return None


def body_rotation(edges, body_frame, imu_frame, bag=None):
    """``(R_body_imu as a scipy Rotation or None, one-line description)``: the rotation that maps imu
    vectors into the body frame, composed along the tree, or None (and why) when there is none. A /tf
    edge of the path that turns by more than ``TF_MAX_MOTION_DEG`` is an ``InputError``."""
    from scipy.spatial.transform import Rotation
    if not imu_frame:
        return None, "the IMU messages have an empty header.frame_id: their attitude is taken as the body's"
    if imu_frame == body_frame:
        return None, f"the IMU is in the body frame {quoted(body_frame)}: no transform needed"
    path = _path(edges, body_frame, imu_frame)
    if path is None:
        return None, (f"no transform from {quoted(body_frame)} to the IMU frame {quoted(imu_frame)} in /tf_static "
                      "or /tf: the IMU's attitude is taken as the body's")
    for key, _ in path:
        if edges[key][2] > TF_MAX_MOTION_DEG:
            raise InputError(f"transform {key[0]} -> {key[1]} turns by {edges[key][2]:.3g} deg during the recording "
                             f"(> {TF_MAX_MOTION_DEG} deg): not a rigid mounting of the IMU", file=bag, field="/tf")
    R = Rotation.identity()
    for key, fwd in path:
        step = Rotation.from_quat(edges[key][0])
        R = R * (step if fwd else step.inv())
    chain = " -> ".join([body_frame] + [k[1] if f else k[0] for k, f in path])
    topics = "/".join(sorted({edges[k][1] for k, _ in path}))
    ypr = R.as_euler("ZYX", degrees=True)
    return R, (f"IMU attitude rotated into {quoted(body_frame)} by the transform {chain} ({topics}; yaw {ypr[0]:.3f}, "
               f"pitch {ypr[1]:.3f}, roll {ypr[2]:.3f} deg about z, y, x)")
