"""ROS messages (built by hand, no ROS install) to requests, and the package's PNG encoder."""

import unittest
from types import SimpleNamespace

import cv2
import numpy as np

import affordance
from affordance import ros
from affordance.v1 import affordance_pb2 as pb


def image(array: np.ndarray, encoding: str, big_endian: bool = False, padding: int = 0):
    """A sensor_msgs/Image: rows of `step` bytes, `padding` of them unused."""
    h, w = array.shape[:2]
    data = array.astype(array.dtype.newbyteorder(">" if big_endian else "<")).tobytes()
    row = len(data) // h
    rows = [data[r * row:(r + 1) * row] + b"\xee" * padding for r in range(h)]
    return SimpleNamespace(height=h, width=w, encoding=encoding, is_bigendian=int(big_endian),
                           step=row + padding, data=b"".join(rows))


def camera_info_ros1(**overrides):
    fields = dict(height=3, width=4, distortion_model="plumb_bob", D=[0.1, -0.2, 0.001, 0.002, 0.03],
                  K=[500.0, 0, 1.5, 0, 510.0, 1.0, 0, 0, 1])
    fields.update(overrides)
    return SimpleNamespace(**fields)


class RosConversionTest(unittest.TestCase):
    depth_mm = np.array([[0, 1000, 1001, 65535], [2, 3, 4, 5], [600, 700, 800, 900]], np.uint16)

    def test_16uc1_millimetres_with_padded_rows(self):
        request = ros.request_from_ros(image(self.depth_mm, "16UC1", padding=6), camera_info_ros1())
        frame = request.frame
        self.assertEqual((frame.width_px, frame.height_px), (4, 3))
        self.assertEqual(frame.encoding, pb.DEPTH_16UC1)
        self.assertEqual(frame.depth_units_per_m, 1000.0)
        np.testing.assert_array_equal(np.frombuffer(frame.data, "<u2").reshape(3, 4), self.depth_mm)
        self.assertEqual((frame.intrinsics.fx_px, frame.intrinsics.fy_px), (500.0, 510.0))
        self.assertEqual((frame.intrinsics.cx_px, frame.intrinsics.cy_px), (1.5, 1.0))
        self.assertEqual(list(frame.intrinsics.distortion), [0.1, -0.2, 0.001, 0.002, 0.03])

    def test_big_endian_16uc1_and_mono16(self):
        for encoding in ("16UC1", "mono16"):
            request = ros.request_from_ros(image(self.depth_mm, encoding, big_endian=True),
                                           camera_info_ros1())
            np.testing.assert_array_equal(
                np.frombuffer(request.frame.data, "<u2").reshape(3, 4), self.depth_mm)

    def test_32fc1_metres_and_ros2_field_names(self):
        metres = self.depth_mm.astype(np.float32) / 1000
        info = SimpleNamespace(height=3, width=4, distortion_model="", d=[], k=[
            400.0, 0, 2.0, 0, 400.0, 1.5, 0, 0, 1])
        request = ros.request_from_ros(image(metres, "32FC1"), info)
        self.assertEqual(request.frame.encoding, pb.DEPTH_32FC1)
        np.testing.assert_array_equal(np.frombuffer(request.frame.data, "<f4").reshape(3, 4),
                                      metres)
        self.assertEqual(list(request.frame.intrinsics.distortion), [])
        self.assertEqual(request.frame.intrinsics.cx_px, 2.0)

    def test_bgr_colour_becomes_rgb_png(self):
        bgr = np.zeros((3, 4, 3), np.uint8)
        bgr[..., 0] = 200  # blue
        request = ros.request_from_ros(image(self.depth_mm, "16UC1"), camera_info_ros1(),
                                       image(bgr, "bgr8", padding=3))
        decoded = cv2.imdecode(np.frombuffer(request.frame.rgb_png, np.uint8), cv2.IMREAD_COLOR)
        np.testing.assert_array_equal(decoded, bgr)  # OpenCV decodes to BGR: the same blue

    def test_what_cannot_be_converted_is_refused(self):
        with self.assertRaisesRegex(ValueError, "equidistant"):
            ros.request_from_ros(image(self.depth_mm, "16UC1"),
                                 camera_info_ros1(distortion_model="equidistant"))
        with self.assertRaisesRegex(ValueError, "CameraInfo is for 640 x 480"):
            ros.request_from_ros(image(self.depth_mm, "16UC1"), camera_info_ros1(width=640,
                                                                                 height=480))
        with self.assertRaisesRegex(ValueError, "encoding 'yuv422'"):
            ros.request_from_ros(image(self.depth_mm, "yuv422"), camera_info_ros1())
        short = image(self.depth_mm, "16UC1")
        short.data = short.data[:10]
        with self.assertRaisesRegex(ValueError, "too short"):
            ros.request_from_ros(short, camera_info_ros1())
        with self.assertRaisesRegex(ValueError, "positive focal"):
            ros.request_from_ros(image(self.depth_mm, "16UC1"), camera_info_ros1(K=[0] * 9))


class PngTest(unittest.TestCase):
    def test_grey16_rgb_and_rgba_decode_to_the_same_pixels(self):
        rng = np.random.default_rng(3)
        grey16 = rng.integers(0, 65535, (7, 5), dtype=np.uint16)
        decoded = cv2.imdecode(np.frombuffer(affordance.encode_png(grey16), np.uint8),
                               cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(decoded, grey16)
        rgb = rng.integers(0, 255, (6, 9, 3), dtype=np.uint8)
        decoded = cv2.imdecode(np.frombuffer(affordance.encode_png(rgb), np.uint8),
                               cv2.IMREAD_COLOR)
        np.testing.assert_array_equal(decoded[..., ::-1], rgb)
        rgba = rng.integers(0, 255, (4, 3, 4), dtype=np.uint8)
        decoded = cv2.imdecode(np.frombuffer(affordance.encode_png(rgba), np.uint8),
                               cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(decoded[..., [2, 1, 0, 3]], rgba)

    def test_intrinsics_from_a_matrix_and_from_four_numbers(self):
        k = [[525.0, 0, 319.5], [0, 526.0, 239.5], [0, 0, 1]]
        request = affordance.Client.recognize_request(np.zeros((480, 640), np.uint16), k)
        self.assertEqual(request.frame.intrinsics.fy_px, 526.0)
        with self.assertRaisesRegex(ValueError, "intrinsics"):
            affordance.Client.recognize_request(np.zeros((4, 4), np.uint16), (1, 2, 3))


if __name__ == "__main__":
    unittest.main()
