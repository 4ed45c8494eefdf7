"""Depth and colour frames as the service takes them: numpy arrays to DepthFrame messages."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from affordance.v1 import affordance_pb2 as pb


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels; distortion in OpenCV order k1 k2 p1 p2 [k3 ...]."""

    fx: float
    fy: float
    cx: float
    cy: float
    distortion: Sequence[float] = field(default_factory=tuple)

    @staticmethod
    def from_matrix(k, distortion: Sequence[float] = ()) -> "Intrinsics":
        """From a 3x3 camera matrix (numpy array or nine numbers, row-major)."""
        k = np.asarray(k, dtype=float).reshape(3, 3)
        return Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], tuple(float(d) for d in distortion))

    def to_proto(self) -> pb.CameraIntrinsics:
        return pb.CameraIntrinsics(fx_px=self.fx, fy_px=self.fy, cx_px=self.cx, cy_px=self.cy,
                                   distortion=list(self.distortion))


def _as_intrinsics(intrinsics) -> Intrinsics:
    if isinstance(intrinsics, Intrinsics):
        return intrinsics
    values = np.asarray(intrinsics, dtype=float)
    if values.shape == (3, 3) or values.size == 9:
        return Intrinsics.from_matrix(values)
    if values.size == 4:
        return Intrinsics(*values.ravel().tolist())
    raise ValueError("intrinsics: give an Intrinsics, a 3x3 camera matrix or (fx, fy, cx, cy)")


def encode_png(image: np.ndarray) -> bytes:
    """A PNG of an 8-bit grey, RGB or RGBA image, or a 16-bit grey one (no filtering)."""
    image = np.ascontiguousarray(image)
    if image.ndim == 2:
        channels = 1
    elif image.ndim == 3 and image.shape[2] in (3, 4):
        channels = image.shape[2]
    else:
        raise ValueError(f"encode_png: an image of shape {image.shape} is neither grey, RGB nor RGBA")
    if image.dtype == np.uint8:
        bit_depth, rows = 8, image
    elif image.dtype == np.uint16 and channels == 1:
        bit_depth, rows = 16, image.astype(">u2")  # PNG samples are big-endian
    else:
        raise ValueError(f"encode_png: {image.dtype} images with {channels} channels are not supported")
    height, width = image.shape[:2]
    colour_type = {1: 0, 3: 2, 4: 6}[channels]
    raw = rows.reshape(height, -1).view(np.uint8)
    scanlines = np.hstack([np.zeros((height, 1), np.uint8), raw]).tobytes()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(scanlines, 6)) + chunk(b"IEND", b""))


def depth_frame(depth: np.ndarray, intrinsics, rgb: Optional[np.ndarray] = None,
                depth_units_per_m: float = 1000.0) -> pb.DepthFrame:
    """A DepthFrame message.

    depth: H x W, uint16 (metres = value / depth_units_per_m; 1000 is millimetres, as OpenNI and
    ROS 16UC1) or float32/float64 metres (NaN or 0: no reading). rgb: optional H x W x 3 uint8
    in RGB order, or PNG bytes, of the same size.
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise ValueError(f"depth: expected an H x W image, got shape {depth.shape}")
    frame = pb.DepthFrame(width_px=depth.shape[1], height_px=depth.shape[0],
                          intrinsics=_as_intrinsics(intrinsics).to_proto())
    if depth.dtype == np.uint16:
        if depth_units_per_m <= 0:
            raise ValueError("depth_units_per_m must be positive")
        frame.encoding = pb.DEPTH_16UC1
        frame.depth_units_per_m = float(depth_units_per_m)
        frame.data = depth.astype("<u2", copy=False).tobytes()
    elif depth.dtype in (np.float32, np.float64):
        frame.encoding = pb.DEPTH_32FC1
        frame.data = depth.astype("<f4", copy=False).tobytes()
    else:
        raise ValueError(f"depth: uint16 or float images, not {depth.dtype}")
    if rgb is not None:
        if isinstance(rgb, (bytes, bytearray)):
            frame.rgb_png = bytes(rgb)
        else:
            rgb = np.asarray(rgb)
            if rgb.shape[:2] != depth.shape:
                raise ValueError(f"rgb: shape {rgb.shape[:2]} differs from the depth's {depth.shape}")
            frame.rgb_png = encode_png(rgb)
    return frame
