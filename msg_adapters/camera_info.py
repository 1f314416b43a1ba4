"""``sensor_msgs/CameraInfo`` <-> numpy, and the CameraInfo of a resized image.

The predicted frames are the camera image resized (a plain resize, no crop:
``dtwm_data.clips``), so their intrinsics are the camera's scaled per axis, the rule of
image_proc's ``resize`` node: ``K`` and ``P`` rows 0 and 1 scale by ``w'/w`` and ``h'/h``
(``fx, cx, fy, cy``, and ``P``'s ``Tx, Ty`` columns with them); ``D``, ``R`` and the
distortion model are kept; binning and ROI are reset (the new image is the whole, unbinned
one). A CameraInfo whose size is zero takes the camera image's size (``image_hw``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .types import MessageError, MessageTypes, as_float64, make_header


@dataclass(frozen=True)
class Intrinsics:
    """What the predicted frames' CameraInfo is built from."""

    height: int
    width: int
    distortion_model: str
    d: np.ndarray
    """Distortion coefficients (any length)."""
    k: np.ndarray
    """(3, 3) camera matrix."""
    r: np.ndarray
    """(3, 3) rectification rotation."""
    p: np.ndarray
    """(3, 4) projection matrix."""
    frame_id: str


def _matrix(msg, name: str, shape: tuple[int, int]) -> np.ndarray:
    values = as_float64(getattr(msg, name))
    if values.size != shape[0] * shape[1]:
        raise MessageError(f"CameraInfo.{name}", f"{values.size} values, expected "
                           f"{shape[0] * shape[1]}")
    if not np.isfinite(values).all():
        raise MessageError(f"CameraInfo.{name}", "non-finite value")
    return values.reshape(shape).copy()


def read_camera_info(msg, image_hw: tuple[int, int] | None = None) -> Intrinsics:
    """A CameraInfo -> :class:`Intrinsics`; MessageError naming the field when unusable."""
    h, w = int(msg.height), int(msg.width)
    if (h == 0 or w == 0) and image_hw is not None:
        h, w = image_hw
    if h <= 0 or w <= 0:
        raise MessageError("CameraInfo.height", f"size {h}x{w} (and no camera image yet)")
    k = _matrix(msg, "k", (3, 3))
    if k[0, 0] <= 0 or k[1, 1] <= 0:
        raise MessageError("CameraInfo.k", f"fx={k[0, 0]}, fy={k[1, 1]}: uncalibrated")
    return Intrinsics(height=h, width=w, distortion_model=str(msg.distortion_model),
                      d=as_float64(msg.d).copy(), k=k, r=_matrix(msg, "r", (3, 3)),
                      p=_matrix(msg, "p", (3, 4)), frame_id=str(msg.header.frame_id))


def scaled(cam: Intrinsics, hw: tuple[int, int]) -> Intrinsics:
    """``cam`` for the same image resized to ``hw`` (image_proc's resize rule)."""
    sy, sx = hw[0] / cam.height, hw[1] / cam.width
    scale = np.array([[sx], [sy], [1.0]])
    return Intrinsics(height=int(hw[0]), width=int(hw[1]),
                      distortion_model=cam.distortion_model, d=cam.d.copy(),
                      k=cam.k * scale, r=cam.r.copy(), p=cam.p * scale, frame_id=cam.frame_id)


def camera_info_msg(cam: Intrinsics, *, types: MessageTypes, stamp, frame_id: str | None = None):
    """A CameraInfo of ``cam`` stamped ``stamp`` (frame ``frame_id``, default the camera's)."""
    # k, r, p are fixed-size float64[9/12] (numpy arrays on both backends); d is a sequence
    return types.make(
        types.CameraInfo, arrays={"d": cam.d},
        k=cam.k.reshape(-1).copy(), r=cam.r.reshape(-1).copy(), p=cam.p.reshape(-1).copy(),
        header=make_header(stamp, cam.frame_id if frame_id is None else frame_id, types),
        height=cam.height, width=cam.width, distortion_model=cam.distortion_model,
        binning_x=0, binning_y=0,
        roi=types.RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
