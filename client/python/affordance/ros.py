"""ROS conventions: sensor_msgs/Image and sensor_msgs/CameraInfo to a RecognizeRequest.

Works on the messages of ROS 1 (CameraInfo.K, .D) and ROS 2 (.k, .d), or on any object with
the same fields; ROS itself is not needed. Depth: 16UC1 (or mono16) millimetres, 32FC1 metres.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from affordance.client import Client
from affordance.frames import Intrinsics
from affordance.v1 import affordance_pb2 as pb

# Distortion models whose coefficients are OpenCV's k1 k2 p1 p2 k3 [k4 k5 k6] order.
_PINHOLE_DISTORTIONS = ("", "none", "plumb_bob", "rational_polynomial")


def _field(message, *names):
    for name in names:
        if hasattr(message, name):
            return getattr(message, name)
    raise ValueError(f"{type(message).__name__} has none of the fields {', '.join(names)}")


def image_to_array(image) -> np.ndarray:
    """The pixels of a sensor_msgs/Image as a numpy array (rows of `step` bytes honoured)."""
    encoding = image.encoding.lower()
    dtypes = {"16uc1": ("u2", 1), "mono16": ("u2", 1), "32fc1": ("f4", 1), "mono8": ("u1", 1),
              "8uc1": ("u1", 1), "rgb8": ("u1", 3), "bgr8": ("u1", 3), "rgba8": ("u1", 4),
              "bgra8": ("u1", 4)}
    if encoding not in dtypes:
        raise ValueError(f"image encoding '{image.encoding}' is not supported "
                         f"(depth: 16UC1, mono16, 32FC1; colour: rgb8, bgr8, rgba8, bgra8, mono8)")
    kind, channels = dtypes[encoding]
    dtype = np.dtype(kind).newbyteorder(">" if image.is_bigendian else "<")
    row_bytes = image.width * channels * dtype.itemsize
    step = image.step or row_bytes
    data = np.frombuffer(bytes(image.data), np.uint8)
    if step < row_bytes or data.size < step * (image.height - 1) + row_bytes:
        raise ValueError(f"image data ({data.size} bytes, step {step}) is too short for "
                         f"{image.width} x {image.height} {image.encoding}")
    if data.size < step * image.height:  # the last row may come without its padding
        data = np.concatenate([data, np.zeros(step * image.height - data.size, np.uint8)])
    rows = data[:step * image.height].reshape(image.height, step)[:, :row_bytes]
    pixels = np.ascontiguousarray(rows).view(dtype).astype(dtype.newbyteorder("="))
    return pixels.reshape(image.height, image.width, channels) if channels > 1 else \
        pixels.reshape(image.height, image.width)


def intrinsics_from_camera_info(info) -> Intrinsics:
    """fx, fy, cx, cy from K and the distortion from D (plumb_bob or rational_polynomial)."""
    k = np.asarray(_field(info, "k", "K"), dtype=float)
    if k.size != 9 or k[0] <= 0 or k[4] <= 0:
        raise ValueError("CameraInfo: K must be a 3x3 camera matrix with positive focal lengths")
    model = (getattr(info, "distortion_model", "") or "").lower()
    d = [float(x) for x in _field(info, "d", "D")]
    if model not in _PINHOLE_DISTORTIONS:
        raise ValueError(f"CameraInfo: distortion model '{model}' is not supported "
                         f"(plumb_bob, rational_polynomial or none); rectify the image first")
    if not any(d):
        d = []
    return Intrinsics.from_matrix(k, d)


def request_from_ros(depth_image, camera_info, rgb_image=None, *, models: Sequence[str] = (),
                     max_objects: int = 0, min_confidence: Optional[float] = None,
                     return_overlay: bool = False, frame_id: int = 0) -> pb.RecognizeRequest:
    """A RecognizeRequest from a depth Image, its CameraInfo and optionally a colour Image."""
    depth = image_to_array(depth_image)
    if depth.dtype == np.uint16:
        units = 1000.0  # REP 118: 16UC1 depth is in millimetres
    elif depth.dtype == np.float32:
        units = 1.0
    else:
        raise ValueError(f"depth image encoding '{depth_image.encoding}': 16UC1 or 32FC1")
    info_size = (getattr(camera_info, "width", 0), getattr(camera_info, "height", 0))
    if info_size not in ((0, 0), (depth_image.width, depth_image.height)):
        raise ValueError(f"CameraInfo is for {info_size[0]} x {info_size[1]}, the depth image is "
                         f"{depth_image.width} x {depth_image.height}")
    rgb = None
    if rgb_image is not None:
        rgb = image_to_array(rgb_image)
        encoding = rgb_image.encoding.lower()
        if encoding.startswith("bgr"):
            rgb = rgb[:, :, 2::-1]
        elif encoding in ("mono8", "8uc1"):
            rgb = np.repeat(rgb[:, :, None], 3, axis=2)
        rgb = np.ascontiguousarray(rgb[:, :, :3])
    return Client.recognize_request(depth, intrinsics_from_camera_info(camera_info), rgb,
                                    depth_units_per_m=units, models=models,
                                    max_objects=max_objects, min_confidence=min_confidence,
                                    return_overlay=return_overlay, frame_id=frame_id)
