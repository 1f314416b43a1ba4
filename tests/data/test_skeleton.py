"""Pinhole projection, skeleton render, centroid recovery, latent reduction, regions."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_data.skeleton import (
    Pinhole,
    hand_centroids,
    hand_masks,
    latent_groups,
    latent_reduce,
    line_style,
    region_positions,
    render_skeletons,
)

CAM = Pinhole.wilor_default()
HW = (keys.CACHE_H, keys.CACHE_W)


def star_hand(center_px, z=0.5, radius_px=30.0, cam=CAM, out_hw=HW):
    """(21, 3) joints whose projection is symmetric about ``center_px`` (x, y) in ``out_hw``:
    the wrist at the centre and four joints per finger on five rays."""
    sx, sy = cam.width / out_hw[1], cam.height / out_hw[0]
    cx, cy = center_px[0] * sx, center_px[1] * sy  # to intrinsics' image
    pts = [(cx, cy)]
    for f in range(5):
        ang = 2 * np.pi * f / 5
        for k in range(1, 5):
            r = radius_px * k / 4 * sx
            pts.append((cx + r * np.cos(ang), cy + r * np.sin(ang)))
    pts = np.array(pts)
    x = (pts[:, 0] - cam.cx) * z / cam.fx
    y = (pts[:, 1] - cam.cy) * z / cam.fy
    return np.stack([x, y, np.full(21, z)], axis=-1)


# ------------------------------------------------------------------------------ pinhole
def test_principal_axis_projects_to_image_centre():
    p = CAM.project(np.array([0.0, 0.0, 0.7]))
    np.testing.assert_allclose(p, [320.0, 240.0])
    np.testing.assert_allclose(CAM.project(np.array([0.0, 0.0, 2.0]), HW), [HW[1] / 2, HW[0] / 2])
    assert CAM.fx == pytest.approx(5000 / 256 * 640)
    assert np.all(np.isnan(CAM.project(np.array([0.1, 0.1, -0.5]))))


def test_projection_offset_and_scaling():
    p = CAM.project(np.array([0.01, -0.02, 0.5]), HW)
    expect_x = (CAM.fx * 0.01 / 0.5 + CAM.cx) * HW[1] / CAM.width
    expect_y = (CAM.fy * -0.02 / 0.5 + CAM.cy) * HW[0] / CAM.height
    np.testing.assert_allclose(p, [expect_x, expect_y])


# ------------------------------------------------------------------------------- render
def _two_hands(t=1):
    j = np.stack([star_hand((130.0, 160.0)), star_hand((300.0, 150.0))])  # (2, 21, 3)
    return np.repeat(j[None], t, axis=0), np.ones((t, 2), dtype=bool)


def test_render_pure_colours_on_black():
    joints, valid = _two_hands(3)
    r = render_skeletons(joints, valid, CAM, HW)
    assert r.shape == (3,) + HW + (3,) and r.dtype == np.uint8
    packed = np.unique(r.reshape(-1, 3).astype(np.int64) @ np.array([65536, 256, 1]))
    allowed = [(0, 0, 0), keys.HAND_COLORS["left"], keys.HAND_COLORS["right"]]
    assert sorted(packed.tolist()) == sorted(r_ * 65536 + g * 256 + b for r_, g, b in allowed)
    left = np.all(r[0] == keys.HAND_COLORS["left"], axis=-1)
    assert left[:, :216].sum() == left.sum() > 0  # the left hand is drawn left of centre


def test_render_skips_invalid_and_unprojectable():
    joints, valid = _two_hands(2)
    valid[1, 1] = False
    joints[0, 0, :, 2] = -0.5  # behind the camera
    r = render_skeletons(joints, valid, CAM, HW)
    m = hand_masks(r)
    assert m[0, 0].sum() == 0 and m[0, 1].sum() > 0
    assert m[1, 0].sum() > 0 and m[1, 1].sum() == 0
    assert np.all(r[0][m[0, 1]] == keys.HAND_COLORS["right"])


def test_line_width_scales_with_image():
    assert line_style((960, 1280))[0] > line_style((480, 640))[0] > line_style((160, 216))[0] - 1
    joints, valid = _two_hands()
    small = hand_masks(render_skeletons(joints, valid, CAM, (160, 216)))[0, 0].sum()
    large = hand_masks(render_skeletons(joints, valid, CAM, (640, 864)))[0, 0].sum()
    assert large > 8 * small  # area grows with both length and width of the strokes


def test_right_hand_wins_where_hands_overlap():
    j = star_hand((200.0, 160.0))
    joints = np.stack([j, j])[None]
    r = render_skeletons(joints, np.ones((1, 2), bool), CAM, HW)
    m = hand_masks(r)
    assert m[0, 0].sum() == 0 and m[0, 1].sum() > 0


# ---------------------------------------------------------------------------- centroids
@pytest.mark.parametrize("out_hw", [HW, (480, 640), (384, 512)])
def test_centroid_recovered_from_render(out_hw):
    centres = [(0.3 * out_hw[1], 0.55 * out_hw[0]), (0.71 * out_hw[1], 0.4 * out_hw[0])]
    joints = np.stack([star_hand(c, out_hw=out_hw) for c in centres])[None]
    r = render_skeletons(joints, np.ones((1, 2), bool), CAM, out_hw)
    cen, valid = hand_centroids(r)
    assert cen.shape == (1, 2, 2) and valid.all()
    for h, (x, y) in enumerate(centres):
        wrist = CAM.project(joints[0, h, 0], out_hw)  # the star's centre is its wrist
        np.testing.assert_allclose(wrist, [x, y], atol=1e-6)
        assert abs(cen[0, h, 0] * out_hw[0] - y) < 0.75
        assert abs(cen[0, h, 1] * out_hw[1] - x) < 0.75


def test_centroid_needs_eight_pixels_and_ignores_grey():
    img = np.zeros((2, 40, 50, 3), dtype=np.uint8)
    img[:, 5:30, 5:30] = 128  # grey panel (TouchWorld variant)
    img[0, 10, 10:17] = keys.HAND_COLORS["left"]  # 7 pixels
    img[1, 10, 10:18] = keys.HAND_COLORS["left"]  # 8 pixels
    img[1, 20:22, 40:44] = keys.HAND_COLORS["right"]  # 8 pixels
    cen, valid = hand_centroids(img)
    np.testing.assert_array_equal(valid, [[False, False], [True, True]])
    assert np.all(cen[0] == 0)
    np.testing.assert_allclose(cen[1, 0], [10.5 / 40, 14.0 / 50], atol=1e-6)
    np.testing.assert_allclose(cen[1, 1], [21.0 / 40, 42.0 / 50], atol=1e-6)


def test_centroid_tolerates_mild_compression_noise():
    img = np.zeros((1, 40, 50, 3), dtype=np.uint8)
    img[0, 10:14, 10:14] = (230, 20, 25)
    img[0, 30:33, 30:34] = (15, 220, 30)
    cen, valid = hand_centroids(img)
    assert valid.all()
    np.testing.assert_allclose(cen[0, 0], [12.0 / 40, 12.0 / 50], atol=1e-6)


# ------------------------------------------------------------------------ latent reduce
@pytest.mark.parametrize("t,latents", [(1, 1), (13, 4), (49, 13)])
def test_latent_groups(t, latents):
    g = latent_groups(t)
    assert g[0] == 0 and g[-1] == latents - 1
    for k in range(1, latents):
        assert np.flatnonzero(g == k).tolist() == list(range(4 * k - 3, 4 * k + 1))


def test_latent_reduce_weighted_mean():
    t = 49
    values = np.repeat(np.arange(t, dtype=np.float32)[:, None, None], 2, axis=1)  # (49, 2, 1)
    values = np.repeat(values, 2, axis=2)  # (49, 2, 2) like centroids
    w = np.ones((t, 2), dtype=bool)
    w[5:9, 1] = False  # right hand absent for the whole latent 2
    w[1:3, 0] = False  # left hand absent on two frames of latent 1
    values[5:9, 1] = np.nan  # ignored where the weight is zero
    red, valid = latent_reduce(values, w)
    assert red.shape == (13, 2, 2) and valid.shape == (13, 2)
    assert red[0, 0, 0] == 0.0
    expect = np.array([0.0] + [4 * k - 1.5 for k in range(1, 13)])
    np.testing.assert_allclose(red[:, 1, 0][valid[:, 1]], expect[valid[:, 1]])
    assert not valid[2, 1] and red[2, 1, 0] == 0.0
    assert valid[1, 0] and red[1, 0, 0] == pytest.approx(3.5)  # mean of frames 3 and 4
    assert valid.sum() == 2 * 13 - 1


def test_latent_reduce_float_weights_and_errors():
    v = np.arange(13, dtype=np.float64)
    w = np.zeros(13)
    w[1], w[4] = 3.0, 1.0
    red, valid = latent_reduce(v, w)
    assert red.shape == (4,) and red[1] == pytest.approx((3 * 1 + 4) / 4)
    np.testing.assert_array_equal(valid, [False, True, False, False])
    with pytest.raises(ValueError, match="1 \\+ 4n"):
        latent_reduce(np.zeros(12), np.ones(12))
    with pytest.raises(ValueError, match="prefix"):
        latent_reduce(np.zeros((13, 2)), np.ones((13, 3)))


# ----------------------------------------------------------------------------- regions
def test_region_positions():
    joints, valid = _two_hands(3)
    joints[:, 1, [0, 5, 9, 13, 17], 2] = [0.4, 0.5, 0.6, 0.7, 0.8]  # palm depth varies
    valid[2, 0] = False
    joints[1, 1, 8] = [1.0, 0.0, 0.5]  # index tip far outside the image
    reg = region_positions(joints, valid, CAM, HW)
    assert reg.shape == (3, 2, 6, 3) and reg.dtype == np.float32
    tips = CAM.project(joints[0, 0, [4, 8, 12, 16, 20]], HW)
    np.testing.assert_allclose(reg[0, 0, :5, :2], tips, rtol=1e-5)
    palm = CAM.project(joints[0, 1, [0, 5, 9, 13, 17]].mean(axis=0), HW)  # 3D mean, then project
    np.testing.assert_allclose(reg[0, 1, 5, :2], palm, rtol=1e-5)
    mean_of_proj = CAM.project(joints[0, 1, [0, 5, 9, 13, 17]], HW).mean(axis=0)
    assert np.abs(mean_of_proj - palm).max() > 1.0  # the two orders really differ here
    assert np.all(reg[2, 0] == 0)
    assert reg[1, 1, 1, 2] == 0 and np.all(reg[1, 1, 1, :2] == 0)
    assert np.all(reg[1, 1, [0, 2, 3, 4, 5], 2] == 1)


def test_regions_land_on_the_render():
    joints, valid = _two_hands()
    r = render_skeletons(joints, valid, CAM, HW)
    reg = region_positions(joints, valid, CAM, HW)
    m = hand_masks(r)
    for h in range(2):
        for k in range(6):
            x, y, ok = reg[0, h, k]
            assert ok == 1
            assert m[0, h, int(y), int(x)], "region point falls on its hand's pixels"


def test_skeleton_centroids_do_not_depend_on_the_camera_resolution():
    """WiLoR's intrinsics scale with the camera image, so the same joints land at the same
    normalised place whatever size the camera publishes (a fixed 640 x 480 camera would not)."""
    from dtwm_data.skeleton import skeleton_centroids

    rng = np.random.default_rng(0)
    z = 0.5
    joints = np.zeros((1, 2, 21, 3))
    for hand, dx in ((0, -0.004), (1, 0.003)):
        joints[0, hand, :, 0] = (dx + rng.uniform(-4e-4, 4e-4, 21)) * z
        joints[0, hand, :, 1] = (0.002 + rng.uniform(-4e-4, 4e-4, 21)) * z
        joints[0, hand, :, 2] = z
    valid = np.ones((1, 2), bool)
    small, ok_small = skeleton_centroids(joints, valid, (480, 640), (96, 128))
    large, ok_large = skeleton_centroids(joints, valid, (960, 1280), (96, 128))
    assert ok_small.all() and ok_large.all()
    np.testing.assert_allclose(small, large, atol=0.02)
    f = 5000 / 256 * 640  # left hand: 0.004 z left of the axis -> x = 0.5 - f 0.004 / 640
    assert abs(small[0, 0, 1] - (0.5 - f * 0.004 / 640)) < 0.03 and small[0, 1, 1] > 0.5
