"""sensor_msgs/Image <-> ndarray: every encoding, padding, byte order, errors, copy semantics."""

from __future__ import annotations

import array
from types import SimpleNamespace

import numpy as np
import pytest

from dtwm_msg_adapters import image
from dtwm_msg_adapters.types import MessageError, as_uint8

RNG = np.random.default_rng(7)
H, W = 5, 7


def _rgb():
    return RNG.integers(0, 256, (H, W, 3), dtype=np.uint8)


def _native(enc: str):
    e = image.ENCODINGS[enc]
    if e.dtype == np.float32:
        out = RNG.standard_normal((H, W)).astype(np.float32)
        out[0, 0], out[1, 2] = np.nan, np.inf
        return out
    shape = (H, W) if e.channels == 1 else (H, W, e.channels)
    return RNG.integers(0, 256, shape, dtype=np.uint8)


@pytest.mark.parametrize("pad", [0, 3])
@pytest.mark.parametrize("enc", ["rgb8", "bgr8", "rgba8", "bgra8"])
def test_rgb_round_trip_every_camera_encoding(types, wire, enc, pad):
    rgb = _rgb()
    bpp = image.ENCODINGS[enc].bytes_per_pixel
    msg = image.rgb_to_image(rgb, enc, types=types, stamp=12.25, frame_id="cam", step=W * bpp + pad)
    assert msg.step == W * bpp + pad and msg.encoding == enc
    for decoded in [msg, *wire(msg)]:
        out = image.image_to_rgb(decoded)
        assert out.shape == (H, W, 3) and out.dtype == np.uint8
        np.testing.assert_array_equal(out, rgb)
        assert decoded.header.frame_id == "cam"


def test_channel_order_on_the_wire(types):
    rgb = np.zeros((1, 1, 3), np.uint8)
    rgb[0, 0] = (10, 20, 30)
    assert list(as_uint8(image.rgb_to_image(rgb, "bgr8", types=types).data)) == [30, 20, 10]
    assert list(as_uint8(image.rgb_to_image(rgb, "rgba8", types=types).data)) == [10, 20, 30, 255]
    assert list(as_uint8(image.rgb_to_image(rgb, "bgra8", types=types).data)) == [30, 20, 10, 255]


def test_mono8_round_trip_and_expansion(types, wire):
    mono = _native("mono8")
    msg = image.array_to_image(mono, types=types, step=W + 5)
    assert msg.encoding == "mono8"
    for decoded in [msg, *wire(msg)]:
        np.testing.assert_array_equal(image.image_to_array(decoded), mono)
        rgb = image.image_to_rgb(decoded)
        np.testing.assert_array_equal(rgb, np.repeat(mono[:, :, None], 3, axis=2))


def test_mono8_from_rgb_is_bt601_luma(types):
    rgb = _rgb()
    luma = image.image_to_array(image.rgb_to_image(rgb, "mono8", types=types))
    expect = np.round(rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]))
    assert np.abs(luma.astype(int) - expect).max() <= 1


@pytest.mark.parametrize("bigendian", [False, True])
@pytest.mark.parametrize("pad", [0, 4, 6])
@pytest.mark.parametrize("enc", list(image.ENCODINGS))
def test_native_round_trip_bitexact(types, wire, enc, pad, bigendian):
    arr = _native(enc)
    bpp = image.ENCODINGS[enc].bytes_per_pixel
    msg = image.array_to_image(arr, enc, types=types, step=W * bpp + pad, bigendian=bigendian)
    assert bool(msg.is_bigendian) == bigendian
    assert len(msg.data) == H * msg.step
    for decoded in [msg, *wire(msg)]:
        out = image.image_to_array(decoded)
        assert out.dtype == arr.dtype.newbyteorder("=") and out.dtype.isnative
        assert out.tobytes() == arr.tobytes()  # NaN / inf bit patterns included


def test_big_endian_32fc1_built_by_hand_decodes():
    values = np.array([[1.5, -2.0, np.pi], [1e-3, 0.0, 7.25]], dtype=">f4")  # (2, 3)
    step = 3 * 4 + 4  # four bytes of padding per row
    raw = bytearray()
    for row in values:
        raw += row.tobytes() + b"\xff\xff\xff\xff"
    msg = SimpleNamespace(height=2, width=3, encoding="32FC1", is_bigendian=1, step=step,
                          data=array.array("B", bytes(raw)))
    out = image.image_to_array(msg)
    assert out.dtype == np.float32 and out.dtype.isnative
    np.testing.assert_array_equal(out, values.astype(np.float32))
    little = SimpleNamespace(**{**vars(msg), "is_bigendian": 0})
    assert not np.array_equal(image.image_to_array(little), out)  # the flag is honoured


def test_padding_bytes_are_ignored():
    rgb = _rgb()
    rows = np.full((H, W * 3 + 9), 0xAB, np.uint8)
    rows[:, : W * 3] = rgb.reshape(H, -1)
    msg = SimpleNamespace(height=H, width=W, encoding="rgb8", is_bigendian=0, step=W * 3 + 9,
                          data=rows.tobytes())
    np.testing.assert_array_equal(image.image_to_rgb(msg), rgb)


def test_duck_typed_data_containers():
    rgb = _rgb()
    base = dict(height=H, width=W, encoding="rgb8", is_bigendian=0, step=W * 3)
    for data in (rgb.tobytes(), bytearray(rgb.tobytes()), array.array("B", rgb.tobytes()),
                 rgb.reshape(-1), list(rgb.reshape(-1))):
        np.testing.assert_array_equal(image.image_to_rgb(SimpleNamespace(**base, data=data)), rgb)


@pytest.mark.parametrize("enc", ["rgb8", "bgr8", "rgba8"])
def test_copy_false_is_read_only_view_copy_true_is_owned(types, enc):
    msg = image.rgb_to_image(_rgb(), enc, types=types)
    buf = as_uint8(msg.data)
    view = image.image_to_rgb(msg, copy=False)
    assert np.shares_memory(view, buf) and not view.flags.writeable
    owned = image.image_to_rgb(msg, copy=True)
    assert not np.shares_memory(owned, buf) and owned.flags.writeable
    assert owned.flags.c_contiguous
    np.testing.assert_array_equal(view, owned)
    native = image.image_to_array(msg, copy=True)
    native[...] = 0  # writable, and does not touch the message
    assert image.image_to_rgb(msg).any()


def test_builder_hands_uint8_data_over_without_the_generated_per_element_path(monkeypatch):
    """The generated rclpy constructor/setter iterate their data argument (per element for a
    numpy array); the builder must never pass data to them."""
    from dtwm_msg_adapters.types import ros_types

    real = ros_types()
    seen = []

    class Spy(real.Image):
        def __init__(self, **kwargs):
            seen.append(set(kwargs))
            super().__init__(**kwargs)

    spy_types = type(real)(**{**{f: getattr(real, f) for f in real.__dataclass_fields__},
                              "Image": Spy})
    rgb = _rgb()
    msg = image.rgb_to_image(rgb, types=spy_types)
    assert seen and "data" not in seen[0]
    assert isinstance(msg.data, array.array) and msg.data.typecode == "B"
    assert msg.data.tobytes() == rgb.tobytes()


def _msg(**over):
    base = dict(height=480, width=640, encoding="rgb8", is_bigendian=0, step=640 * 3,
                data=bytes(480 * 640 * 3))
    return SimpleNamespace(**{**base, **over})


def test_errors_name_the_field():
    with pytest.raises(MessageError, match=r"^Image\.data: length 100 != height\*step = 921600$"):
        image.image_to_rgb(_msg(data=bytes(100)))
    with pytest.raises(MessageError, match=r"^Image\.data: length 1228800 != height\*step"):
        image.image_to_rgb(_msg(data=bytes(1228800)))
    with pytest.raises(MessageError, match=r"^Image\.encoding: unknown encoding 'yuv422'"):
        image.image_to_rgb(_msg(encoding="yuv422"))
    with pytest.raises(MessageError, match=r"^Image\.step: 1000 < width\*bytes_per_pixel = 1920"):
        image.image_to_array(_msg(step=1000, data=bytes(480 * 1000)))
    with pytest.raises(MessageError, match=r"^Image\.height: empty image"):
        image.image_to_array(_msg(height=0, data=b""))
    with pytest.raises(MessageError, match=r"^Image\.encoding: '32FC1' is not a camera encoding"):
        image.image_to_rgb(_msg(encoding="32FC1", width=1, step=4, data=bytes(480 * 4)))
    err = None
    try:
        image.image_to_rgb(_msg(data=b""))
    except MessageError as exc:
        err = exc
    assert isinstance(err, ValueError) and err.field == "Image.data"
    assert str(err).startswith("Image.data:")


def test_builder_rejects_bad_arrays(types):
    with pytest.raises(ValueError, match="rgb8 must be non-empty"):
        image.array_to_image(np.zeros((4, 4, 4), np.uint8), "rgb8", types=types)
    with pytest.raises(ValueError, match="32FC1"):
        image.array_to_image(np.zeros((4, 4), np.float64), "32FC1", types=types)
    with pytest.raises(ValueError, match="step 5 < width"):
        image.array_to_image(np.zeros((4, 4, 3), np.uint8), "rgb8", types=types, step=5)
    with pytest.raises(ValueError, match="cannot infer"):
        image.array_to_image(np.zeros((4, 4, 2), np.uint8), types=types)
    with pytest.raises(MessageError, match="Image.encoding"):
        image.array_to_image(np.zeros((4, 4), np.uint8), "8UC9", types=types)


# ---------------------------------------------------------------- CompressedImage
def test_compressed_png_round_trip_and_jpeg_close(types):
    from dtwm_msg_adapters.image import compressed_to_rgb, rgb_to_compressed

    rng = np.random.default_rng(1)
    rgb = np.kron(rng.integers(0, 255, (6, 8, 3)), np.ones((8, 8, 1))).astype(np.uint8)
    png = rgb_to_compressed(rgb, "png", types=types, stamp=2.5, frame_id="cam")
    assert png.format == "rgb8; png compressed bgr8" and png.header.frame_id == "cam"
    np.testing.assert_array_equal(compressed_to_rgb(png), rgb)
    # jpeg (quality 90) is lossy: on a smooth image it is within a grey level or two
    y, x = np.mgrid[0:48, 0:64]
    smooth = np.stack([x * 4, y * 5, (x + y) * 2], -1).astype(np.uint8)
    jpg = rgb_to_compressed(smooth, "jpeg", types=types, stamp=2.5)
    assert "jpeg" in jpg.format
    assert np.abs(compressed_to_rgb(jpg).astype(int) - smooth).mean() < 2.0
    # a grey png comes back as RGB
    import cv2

    ok, buf = cv2.imencode(".png", rgb[:, :, 0])
    grey = types.make(types.CompressedImage, arrays={"data": buf.reshape(-1)},
                      header=png.header, format="png")
    out = compressed_to_rgb(grey)
    assert out.shape == rgb.shape and (out[:, :, 0] == rgb[:, :, 0]).all()


@pytest.mark.parametrize("fmt, data, field", [
    ("jpeg", b"", "CompressedImage.data"),
    ("jpeg", b"\xff\xd8garbage", "CompressedImage.data"),
    ("h264", b"\x00\x00\x01", "CompressedImage.format"),
    ("16UC1; compressedDepth png", b"\x89PNG", "CompressedImage.format"),
])
def test_bad_compressed_names_the_field(types, fmt, data, field):
    from dtwm_msg_adapters.image import compressed_to_rgb

    msg = types.make(types.CompressedImage, arrays={"data": np.frombuffer(data, np.uint8)},
                     header=types.Header(stamp=types.Time(sec=1, nanosec=0), frame_id=""),
                     format=fmt)
    with pytest.raises(MessageError, match=field):
        compressed_to_rgb(msg)
