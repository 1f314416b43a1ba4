"""``sensor_msgs/Image`` and ``sensor_msgs/CompressedImage`` <-> numpy.

Supported encodings (REP-118 / ``sensor_msgs/image_encodings.hpp`` names): ``rgb8``, ``bgr8``,
``rgba8``, ``bgra8``, ``mono8`` (camera frames) and ``32FC1`` (the glove pressure raster).

Layout rules the readers enforce (a violation raises :class:`MessageError` naming the field):

- ``encoding`` is one of the above;
- ``height`` and ``width`` are positive;
- ``step`` (bytes per row) is at least ``width * bytes_per_pixel``; bytes past that in each row
  are padding and are ignored;
- ``len(data) == height * step`` exactly;
- ``is_bigendian`` (non-zero = big-endian) gives the byte order of multi-byte pixels; a
  big-endian ``32FC1`` is byte-swapped to native floats.

Readers return a zero-copy, read-only view of the message buffer unless ``copy=True`` (or the
data must be converted, e.g. byte-swapped or mono8 expanded to RGB). ``copy=False`` views may be
strided (a padded ``step``, bgr8 read as RGB) and keep the message's buffer alive.

``CompressedImage`` (jpeg or png, what image_transport's ``compressed`` plugin publishes on
``<camera>/compressed``) is decoded with OpenCV by :func:`compressed_to_rgb` and written by
:func:`rgb_to_compressed`; ``format`` follows image_transport (``"rgb8; jpeg compressed bgr8"``,
or a bare ``"jpeg"`` / ``"png"``). A payload that is empty, of another format or does not
decode raises :class:`MessageError` naming ``CompressedImage.format`` or ``.data``.

Builders take an array already in the target encoding's layout (:func:`array_to_image`) or RGB
(:func:`rgb_to_image`) and a :class:`~dtwm_msg_adapters.types.MessageTypes`; with native byte
order and no padding the array's buffer is handed to the message without a per-element copy
(rclpy: one memcpy; rosbags: the message shares the array's memory).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from .types import MessageError, MessageTypes, as_uint8, make_header


@dataclass(frozen=True)
class Encoding:
    """Pixel layout of one image encoding."""

    name: str
    dtype: np.dtype
    """Native-order element type."""
    channels: int

    @property
    def bytes_per_pixel(self) -> int:
        return self.dtype.itemsize * self.channels


ENCODINGS = {
    e.name: e
    for e in (
        Encoding("rgb8", np.dtype(np.uint8), 3),
        Encoding("bgr8", np.dtype(np.uint8), 3),
        Encoding("rgba8", np.dtype(np.uint8), 4),
        Encoding("bgra8", np.dtype(np.uint8), 4),
        Encoding("mono8", np.dtype(np.uint8), 1),
        Encoding("32FC1", np.dtype(np.float32), 1),
    )
}
CAMERA_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")
_NATIVE_BIG = sys.byteorder == "big"
# channel index of R, G, B in each camera encoding (mono8 is expanded separately)
_RGB_INDEX = {"rgb8": (0, 1, 2), "bgr8": (2, 1, 0), "rgba8": (0, 1, 2), "bgra8": (2, 1, 0)}


def encoding_of(name: Any) -> Encoding:
    """The :class:`Encoding` called ``name``; ``MessageError('Image.encoding')`` if unknown."""
    enc = ENCODINGS.get(str(name))
    if enc is None:
        raise MessageError(
            "Image.encoding", f"unknown encoding {str(name)!r}; supported: {', '.join(ENCODINGS)}"
        )
    return enc


def check_layout(msg: Any) -> Encoding:
    """Validate ``msg``'s encoding / height / width / step / data length; return the encoding."""
    enc = encoding_of(msg.encoding)
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        field = "Image.height" if height <= 0 else "Image.width"
        raise MessageError(field, f"empty image ({height} x {width})")
    row = width * enc.bytes_per_pixel
    if step < row:
        raise MessageError("Image.step", f"{step} < width*bytes_per_pixel = {row}")
    n = len(msg.data)
    if n != height * step:
        raise MessageError("Image.data", f"length {n} != height*step = {height * step}")
    return enc


def image_to_array(msg: Any, copy: bool = False) -> np.ndarray:
    """An Image in its native layout: (H, W) for one channel, else (H, W, C); native byte order.

    ``copy=False`` returns a read-only view of the message buffer when no conversion is needed;
    ``copy=True`` always returns a new C-contiguous writable array.
    """
    enc = check_layout(msg)
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    rows = as_uint8(msg.data).reshape(h, step)[:, : w * enc.bytes_per_pixel]  # (H, W*bpp)
    if enc.dtype.itemsize == 1:
        arr = rows
        swapped = False
    else:
        big = bool(msg.is_bigendian)
        arr = rows.view(enc.dtype.newbyteorder(">" if big else "<"))  # (H, W*C)
        swapped = big != _NATIVE_BIG
        if swapped:
            arr = arr.astype(enc.dtype)  # byte-swap into a new native array
    shape = (h, w) if enc.channels == 1 else (h, w, enc.channels)
    arr = arr.reshape(shape)
    if copy and not swapped:
        return np.array(arr, order="C", copy=True)
    if not swapped:
        arr = arr.view()
        arr.flags.writeable = False
    return arr


def image_to_rgb(msg: Any, copy: bool = False) -> np.ndarray:
    """A camera Image (rgb8, bgr8, rgba8, bgra8, mono8) -> (H, W, 3) uint8 RGB.

    ``copy=False``: rgb8/bgr8/rgba8/bgra8 come back as a read-only (possibly strided) view of the
    message buffer; mono8 is always expanded into a new array. ``copy=True``: always a new
    C-contiguous writable array.
    """
    enc = encoding_of(msg.encoding)
    if enc.name not in CAMERA_ENCODINGS:
        raise MessageError(
            "Image.encoding",
            f"{enc.name!r} is not a camera encoding; expected one of {', '.join(CAMERA_ENCODINGS)}",
        )
    native = image_to_array(msg, copy=False)
    if enc.name == "mono8":
        return np.repeat(native[:, :, None], 3, axis=2)  # (H, W) -> (H, W, 3)
    bgr = _RGB_INDEX[enc.name][0] == 2
    if copy:
        return _pick_channels(native, (2, 1, 0)) if bgr else np.array(native[:, :, :3], order="C")
    return native[:, :, 2::-1] if bgr else native[:, :, :3]  # read-only views


def _pick_channels(src: np.ndarray, order: tuple[int, ...]) -> np.ndarray:
    """New (H, W, len(order)) array of ``src``'s channels ``order``. One strided copy per
    channel: about 8x faster than copying a reversed-stride view (``src[..., ::-1]``)."""
    out = np.empty(src.shape[:2] + (len(order),), dtype=src.dtype)
    for dst, ch in enumerate(order):
        out[:, :, dst] = src[:, :, ch]
    return out


def array_to_image(array: np.ndarray, encoding: str | None = None, *, types: MessageTypes,
                   stamp: Any = 0.0, frame_id: str = "", step: int | None = None,
                   bigendian: bool | None = None):
    """An array already in ``encoding``'s layout -> Image.

    Args:
        array: (H, W) or (H, W, C) of the encoding's dtype (uint8, or float32 for 32FC1).
        encoding: None infers it: uint8 (H, W) mono8, (H, W, 3) rgb8, (H, W, 4) rgba8; float32
            (H, W) 32FC1.
        types: the backend's message classes (``ros_types()`` / ``rosbags_types(store)``).
        stamp: header stamp, float seconds or a Time-like object.
        frame_id: header frame id.
        step: bytes per row; None = no padding. Padding bytes are zeros.
        bigendian: byte order to write; None = this machine's (what a subscriber expects).
    """
    array = np.asarray(array)
    enc = encoding_of(encoding if encoding is not None else _infer_encoding(array))
    h, w = _check_array(array, enc)
    row = w * enc.bytes_per_pixel
    step = row if step is None else int(step)
    if step < row:
        raise ValueError(f"step {step} < width*bytes_per_pixel = {row}")
    big = _NATIVE_BIG if bigendian is None else bool(bigendian)
    if enc.dtype.itemsize > 1:
        array = array.astype(enc.dtype.newbyteorder(">" if big else "<"), copy=False)
    if step == row and array.flags.c_contiguous:
        data = array.reshape(-1).view(np.uint8)  # fast path: the caller's buffer, no copy yet
    else:
        data = np.zeros((h, step), dtype=np.uint8)  # (H, step) with zero padding
        data[:, :row] = np.ascontiguousarray(array).reshape(h, -1).view(np.uint8)
    return types.make(
        types.Image,
        arrays={"data": data},
        header=make_header(stamp, frame_id, types),
        height=h,
        width=w,
        encoding=enc.name,
        is_bigendian=int(big),
        step=step,
    )


def rgb_to_image(rgb: np.ndarray, encoding: str = "rgb8", *, types: MessageTypes,
                 stamp: Any = 0.0, frame_id: str = "", step: int | None = None):
    """(H, W, 3) uint8 RGB -> a camera Image in ``encoding`` (channels reordered; alpha 255;
    mono8 by ITU-R BT.601 luma, rounded)."""
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    if encoding not in CAMERA_ENCODINGS:
        raise ValueError(f"encoding must be one of {CAMERA_ENCODINGS}, got {encoding!r}")
    if encoding == "mono8":
        luma = rgb.astype(np.uint32) @ np.array([299, 587, 114], dtype=np.uint32)  # (H, W)
        native = ((luma + 500) // 1000).astype(np.uint8)
    elif encoding == "rgb8":
        native = rgb
    else:
        order = _RGB_INDEX[encoding]  # RGB -> BGR is its own inverse
        if encoding in ("rgba8", "bgra8"):
            native = np.full(rgb.shape[:2] + (4,), 255, dtype=np.uint8)  # alpha stays 255
            native[:, :, :3] = _pick_channels(rgb, order)
        else:
            native = _pick_channels(rgb, order)
    return array_to_image(native, encoding, types=types, stamp=stamp, frame_id=frame_id,
                          step=step)


def _infer_encoding(array: np.ndarray) -> str:
    if array.dtype == np.float32 and array.ndim == 2:
        return "32FC1"
    if array.dtype == np.uint8:
        if array.ndim == 2:
            return "mono8"
        if array.ndim == 3 and array.shape[2] in (3, 4):
            return "rgb8" if array.shape[2] == 3 else "rgba8"
    raise ValueError(f"cannot infer an encoding for an array of shape {array.shape} "
                     f"and dtype {array.dtype}; pass encoding=")


def _check_array(array: np.ndarray, enc: Encoding) -> tuple[int, int]:
    want = "(H, W)" if enc.channels == 1 else f"(H, W, {enc.channels})"
    ok_shape = (array.ndim == 2 and enc.channels == 1) or (
        array.ndim == 3 and array.shape[2] == enc.channels
    )
    if array.ndim == 3 and array.shape[2] == 1 and enc.channels == 1:
        ok_shape = True
    same_type = array.dtype.kind == enc.dtype.kind and array.dtype.itemsize == enc.dtype.itemsize
    if not ok_shape or not same_type or 0 in array.shape[:2]:
        raise ValueError(f"array for {enc.name} must be non-empty {want} {enc.dtype}, "
                         f"got {array.shape} {array.dtype}")
    return int(array.shape[0]), int(array.shape[1])


# ---------------------------------------------------------------- CompressedImage
COMPRESSED_FORMATS = ("jpeg", "png")
_FORMAT_ALIASES = {"jpeg": "jpeg", "jpg": "jpeg", "png": "png"}


def compressed_format(fmt: Any) -> str:
    """``"jpeg"`` or ``"png"`` from a CompressedImage ``format`` (``"jpeg"``, ``"png"``,
    ``"rgb8; jpeg compressed bgr8"`` ...); MessageError('CompressedImage.format') otherwise."""
    words = str(fmt).lower().replace(";", " ").split()
    found = {_FORMAT_ALIASES[w] for w in words if w in _FORMAT_ALIASES}
    if len(found) != 1 or "compresseddepth" in words:
        raise MessageError("CompressedImage.format", f"{str(fmt)!r}: expected jpeg or png "
                           "(image_transport's compressed format, e.g. 'rgb8; jpeg compressed "
                           "bgr8'); compressedDepth and video codecs are not supported")
    return found.pop()


def compressed_to_rgb(msg: Any) -> np.ndarray:
    """A jpeg/png CompressedImage -> new (H, W, 3) uint8 RGB (grey images expanded)."""
    import cv2

    compressed_format(msg.format)
    data = as_uint8(msg.data)
    if data.size == 0:
        raise MessageError("CompressedImage.data", "empty")
    # IMREAD_COLOR: 3-channel BGR whatever the stored channels (grey, alpha, 16-bit png)
    bgr = cv2.imdecode(np.ascontiguousarray(data), cv2.IMREAD_COLOR)
    if bgr is None or bgr.ndim != 3 or bgr.shape[2] != 3 or 0 in bgr.shape[:2]:
        raise MessageError("CompressedImage.data", f"{data.size} bytes that OpenCV cannot "
                           f"decode as {compressed_format(msg.format)}")
    return _pick_channels(bgr, (2, 1, 0))


def rgb_to_compressed(rgb: np.ndarray, fmt: str = "jpeg", *, types: MessageTypes,
                      stamp: Any = 0.0, frame_id: str = "", quality: int = 90):
    """(H, W, 3) uint8 RGB -> CompressedImage, ``format`` as image_transport writes it."""
    import cv2

    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    if fmt not in COMPRESSED_FORMATS:
        raise ValueError(f"fmt must be one of {COMPRESSED_FORMATS}, got {fmt!r}")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)] if fmt == "jpeg" else []
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", _pick_channels(rgb, (2, 1, 0)),
                           params)
    if not ok:
        raise ValueError(f"OpenCV could not encode a {rgb.shape} image as {fmt}")
    return types.make(types.CompressedImage, arrays={"data": buf.reshape(-1)},
                      header=make_header(stamp, frame_id, types),
                      format=f"rgb8; {fmt} compressed bgr8")
