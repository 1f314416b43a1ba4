"""Pinhole projection of WiLoR joints (owned further by the data-core work: rendering,
centroid recovery, region positions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import keys


@dataclass(frozen=True)
class Pinhole:
    """A fixed pinhole camera for projecting camera-frame joints (metres) to pixels."""

    fx: float
    """Focal length along x, pixels."""
    fy: float
    """Focal length along y, pixels."""
    cx: float
    """Principal point x, pixels."""
    cy: float
    """Principal point y, pixels."""
    width: int = keys.CAMERA_W
    """Image width the intrinsics refer to."""
    height: int = keys.CAMERA_H
    """Image height the intrinsics refer to."""

    def __post_init__(self):
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise ValueError(f"invalid pinhole {self}")

    @classmethod
    def wilor_default(cls, width: int = keys.CAMERA_W, height: int = keys.CAMERA_H) -> "Pinhole":
        """WiLoR's full-image convention: f = 5000/256 * max(W, H), principal point at the centre."""
        f = keys.WILOR_FOCAL_SCALE * max(width, height)
        return cls(fx=f, fy=f, cx=width / 2.0, cy=height / 2.0, width=width, height=height)

    def project(self, points: np.ndarray, out_hw: tuple[int, int] | None = None) -> np.ndarray:
        """(..., 3) camera-frame points -> (..., 2) pixel (x, y) in an image of ``out_hw``.

        ``out_hw`` rescales from the intrinsics' image size (as resizing the frame would);
        points at or behind the camera (z <= 0) give NaN.
        """
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = self.fx * points[..., 0] / z + self.cx
            y = self.fy * points[..., 1] / z + self.cy
        bad = ~(z > 1e-6)
        x = np.where(bad, np.nan, x)
        y = np.where(bad, np.nan, y)
        if out_hw is not None:
            x = x * (out_hw[1] / self.width)
            y = y * (out_hw[0] / self.height)
        return np.stack([x, y], axis=-1)
