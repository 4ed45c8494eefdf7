#!/usr/bin/env python3
"""A minimal ROS 2 node: recognises each depth frame and logs what the objects afford.

Subscribes to a depth image and its camera info (e.g. /camera/depth/image_rect_raw and
/camera/depth/camera_info of a RealSense), converts them with affordance.ros and calls the
service. Run with ROS 2 sourced and PYTHONPATH including build/python:

    python3 client/python/examples/ros_node.py --ros-args -p server:=127.0.0.1:50051
"""

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

import affordance
from affordance import ros


class AffordanceNode(Node):
    def __init__(self):
        super().__init__("affordance")
        self.client = affordance.connect(self.declare_parameter("server", "127.0.0.1:50051").value)
        self.info = None
        self.create_subscription(CameraInfo, "camera/depth/camera_info", self.on_info, 1)
        self.create_subscription(Image, "camera/depth/image_rect_raw", self.on_depth, 1)

    def on_info(self, info: CameraInfo) -> None:
        self.info = info

    def on_depth(self, depth: Image) -> None:
        if self.info is None:
            return
        try:
            answer = self.client.recognize_proto(ros.request_from_ros(depth, self.info))
        except (affordance.AffordanceError, ValueError) as error:
            self.get_logger().warning(str(error))
            return
        for obj in answer.objects:
            self.get_logger().info(f"{obj.model}: available {obj.available()}, hidden {obj.hidden()}")


def main() -> None:
    rclpy.init()
    rclpy.spin(AffordanceNode())


if __name__ == "__main__":
    main()
