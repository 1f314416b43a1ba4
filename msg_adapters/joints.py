"""Hand joints (``geometry_msgs/PoseArray``) <-> (21, 3) arrays.

The message: ``header.frame_id`` the camera frame (``C.CAMERA_FRAME_ID``), ``poses`` the 21
joints in OpenPose order (wrist first, fingertips 4/8/12/16/20), ``position`` in metres in that
frame, ``orientation`` unused (written as the identity). An empty ``poses`` means the hand was
not detected.

Reading applies the corpus's validity rule (paper, appendix "Dataset and preprocessing"; the
same rule as ``dtwm_data.joints.joints_valid``, restated here because this package may only
import ``dtwm_data.keys``): a record that is non-finite, entirely zero or has a coordinate with
|v| > ``keys.JOINT_ABS_MAX`` counts as not detected, with the reason reported. A pose count
other than 0 or 21 is a malformed message (:class:`MessageError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dtwm_data import keys

from . import contract as C
from .types import MessageError, MessageTypes, make_header

DETECTED = ""
EMPTY = "empty"
NON_FINITE = "non_finite"
ALL_ZERO = "all_zero"
OUT_OF_RANGE = "out_of_range"
REASONS = (EMPTY, NON_FINITE, ALL_ZERO, OUT_OF_RANGE)
"""Why a hand counts as not detected."""


@dataclass(frozen=True)
class HandJoints:
    """One hand's joints as read from a PoseArray."""

    joints: np.ndarray | None
    """(21, 3) float64 positions, metres, camera frame; None when not detected."""
    reason: str = DETECTED
    """'' when detected; otherwise one of :data:`REASONS`."""

    @property
    def detected(self) -> bool:
        return self.joints is not None


def joints_reason(joints: np.ndarray, abs_max: float = keys.JOINT_ABS_MAX) -> str:
    """Validity of a (21, 3) record: '' if valid, else the first failing rule's reason."""
    if not np.isfinite(joints).all():
        return NON_FINITE
    if not joints.any():
        return ALL_ZERO
    if (np.abs(joints) > abs_max).any():
        return OUT_OF_RANGE
    return DETECTED


def read_joints(msg: Any, abs_max: float = keys.JOINT_ABS_MAX) -> HandJoints:
    """A PoseArray -> :class:`HandJoints` (joints or None, and why).

    Raises:
        MessageError: ``PoseArray.poses`` holds neither 0 nor 21 poses.
    """
    poses = msg.poses
    n = len(poses)
    if n == 0:
        return HandJoints(None, EMPTY)
    if n != keys.NUM_JOINTS:
        raise MessageError(
            "PoseArray.poses", f"{n} poses, expected {keys.NUM_JOINTS} (or 0 = not detected)"
        )
    joints = np.array(
        [(p.position.x, p.position.y, p.position.z) for p in poses], dtype=np.float64
    )  # (21, 3)
    reason = joints_reason(joints, abs_max)
    return HandJoints(joints if reason == DETECTED else None, reason)


def pose_array_to_joints(msg: Any) -> np.ndarray | None:
    """A PoseArray -> (21, 3) float64 joints, or None when the hand was not detected."""
    return read_joints(msg).joints


def joints_to_pose_array(joints: np.ndarray | None, *, types: MessageTypes, stamp: Any = 0.0,
                         frame_id: str = C.CAMERA_FRAME_ID):
    """(21, 3) joints -> PoseArray; None, or any non-finite value, -> an empty PoseArray
    ("not detected")."""
    poses = []
    if joints is not None:
        joints = np.asarray(joints, dtype=np.float64)
        if joints.shape != (keys.NUM_JOINTS, 3):
            raise ValueError(f"joints must be ({keys.NUM_JOINTS}, 3), got {joints.shape}")
        if np.isfinite(joints).all():
            poses = [_pose(types, x, y, z) for x, y, z in joints.tolist()]
    return types.PoseArray(header=make_header(stamp, frame_id, types), poses=poses)


def _pose(types: MessageTypes, x: float, y: float, z: float):
    return types.Pose(
        position=types.Point(x=x, y=y, z=z),
        orientation=types.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
    )
