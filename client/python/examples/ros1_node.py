#!/usr/bin/env python3
"""A minimal ROS 1 node (rospy, as Debian 12 packages it): recognises each depth frame and
publishes what the objects afford.

Subscribes to a depth image and its camera info (camera/depth/image_rect_raw and
camera/depth/camera_info, remappable), converts them with affordance.ros, calls the service and
publishes one std_msgs/String per frame on affordance/objects: a JSON object with the frame's
stamp and, per object named, its model, confidence, camera_from_object (row-major 4x4, metres)
and the affordances available and hidden now. A frame the service refuses is logged and
skipped. Run with a ROS master up and PYTHONPATH including build/python:

    python3 client/python/examples/ros1_node.py _server:=127.0.0.1:50051
"""

import json

import rospy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String

import affordance
from affordance import ros


class AffordanceNode:
    def __init__(self):
        self.client = affordance.connect(rospy.get_param("~server", "127.0.0.1:50051"))
        self.info = None
        self.objects = rospy.Publisher("affordance/objects", String, queue_size=10)
        rospy.Subscriber("camera/depth/camera_info", CameraInfo, self.on_info, queue_size=1)
        rospy.Subscriber("camera/depth/image_rect_raw", Image, self.on_depth, queue_size=1,
                         buff_size=2**24)

    def on_info(self, info: CameraInfo) -> None:
        self.info = info

    def on_depth(self, depth: Image) -> None:
        if self.info is None:
            return
        try:
            answer = self.client.recognize_proto(ros.request_from_ros(depth, self.info))
        except (affordance.AffordanceError, ValueError) as error:
            rospy.logwarn(str(error))
            return
        named = []
        for obj in answer.objects:
            rospy.loginfo(f"{obj.model}: available {obj.available()}, hidden {obj.hidden()}")
            named.append({"model": obj.model, "confidence": obj.confidence,
                          "camera_from_object": obj.camera_from_object.flatten().tolist(),
                          "available": obj.available(), "hidden": obj.hidden()})
        self.objects.publish(String(json.dumps(
            {"stamp": depth.header.stamp.to_sec(), "objects": named})))


def main() -> None:
    rospy.init_node("affordance")
    AffordanceNode()
    rospy.spin()


if __name__ == "__main__":
    main()
