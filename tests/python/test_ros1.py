"""The ROS 1 node (client/python/examples/ros1_node.py) in a real ROS graph: Debian's rosmaster
on a loopback port, the node as its own process, and this test as a second node that publishes
a rendered depth frame and its camera info as sensor_msgs and reads what the node publishes."""

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np

import affordance
import box_scene
from server import Affordd, connect

BOX_SIZE_M = (0.12, 0.08, 0.05)
EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "client", "python", "examples")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Ros1NodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="afford_ros1_")
        port = free_port()
        # The graph on loopback only, its logs in the scratch folder.
        os.environ.update({"ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
                           "ROS_HOME": cls.dir, "ROS_LOG_DIR": cls.dir})
        cls.master = subprocess.Popen(["/usr/bin/rosmaster", "--core", "-p", str(port)],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cls.server = Affordd("--no-demo-models")
        box_path = os.path.join(cls.dir, "ros_box.obj")
        with open(box_path, "w") as f:
            f.write(box_scene.box_obj(BOX_SIZE_M))
        with connect(cls.server.address) as client:
            client.add_model(box_path, category="box", scale_to_m=0.001, wait=True)
        cls.node_log = open(os.path.join(cls.dir, "node.log"), "wb")
        cls.node = subprocess.Popen(
            [sys.executable, os.path.join(EXAMPLES, "ros1_node.py"),
             f"_server:={cls.server.address}"],
            stdout=cls.node_log, stderr=subprocess.STDOUT)

    @classmethod
    def tearDownClass(cls):
        for process in (cls.node, cls.master):
            process.terminate()
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        cls.node_log.close()
        cls.server.stop()
        shutil.rmtree(cls.dir, ignore_errors=True)

    def node_output(self) -> str:
        with open(os.path.join(self.dir, "node.log"), encoding="utf-8", errors="replace") as f:
            return f.read()

    def test_the_node_names_the_box_in_a_published_frame(self):
        import rospy
        from sensor_msgs.msg import CameraInfo, Image
        from std_msgs.msg import String

        rospy.init_node("afford_test", anonymous=True, disable_signals=True)
        world_from_camera = box_scene.look_at([0.15, -0.55, 0.55], [0.0, 0.0, 0.03])
        depth_mm, world_from_box = box_scene.render(BOX_SIZE_M, 0.35, world_from_camera)
        info = CameraInfo(height=box_scene.HEIGHT, width=box_scene.WIDTH,
                          distortion_model="plumb_bob", D=[0.0] * 5,
                          K=[box_scene.FX, 0, box_scene.CX, 0, box_scene.FY, box_scene.CY, 0, 0, 1])
        image = Image(height=box_scene.HEIGHT, width=box_scene.WIDTH, encoding="16UC1",
                      is_bigendian=0, step=2 * box_scene.WIDTH,
                      data=depth_mm.astype("<u2").tobytes())
        answers = []
        got = threading.Event()

        def on_objects(message: String) -> None:
            answers.append(json.loads(message.data))
            got.set()

        rospy.Subscriber("affordance/objects", String, on_objects)
        infos = rospy.Publisher("camera/depth/camera_info", CameraInfo, queue_size=1, latch=True)
        depths = rospy.Publisher("camera/depth/image_rect_raw", Image, queue_size=1)
        infos.publish(info)
        # Frames at 2 Hz until the node has answered one (the subscriptions connect in their
        # own time), at most 60 s.
        deadline = time.monotonic() + 60
        while not got.is_set() and time.monotonic() < deadline:
            image.header.stamp = rospy.Time.now()
            depths.publish(image)
            got.wait(0.5)
        self.assertTrue(got.is_set(), "no answer on affordance/objects:\n" + self.node_output())
        objects = answers[0]["objects"]
        self.assertEqual([o["model"] for o in objects], ["ros_box"], self.node_output())
        found = np.array(objects[0]["camera_from_object"]).reshape(4, 4)
        truth = np.linalg.inv(world_from_camera) @ world_from_box
        centre = np.array([0.0, 0.0, BOX_SIZE_M[2] / 2, 1.0])
        self.assertLess(np.linalg.norm((found @ centre - truth @ centre)[:3]), 0.01)
        # What the node publishes is what the service answers for the same depth frame.
        with connect(self.server.address) as client:
            direct = client.recognize(depth_mm, affordance.Intrinsics(
                box_scene.FX, box_scene.FY, box_scene.CX, box_scene.CY))
        self.assertEqual(len(direct.objects), 1)
        self.assertEqual(objects[0]["available"], direct.objects[0].available())
        self.assertEqual(objects[0]["hidden"], direct.objects[0].hidden())
        self.assertAlmostEqual(objects[0]["confidence"], direct.objects[0].confidence, places=9)
        self.assertIn("ros_box: available " + str(direct.objects[0].available()),
                      self.node_output())


if __name__ == "__main__":
    unittest.main()
