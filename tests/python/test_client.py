"""The Python client (client/python/affordance) against the real affordd on loopback, and the
CLIs on the same frames. $AFFORDD, $AFFORD and $AFFORDCTL name the binaries (CTest sets them)."""

import hashlib
import json
import os
import sys
import tempfile
import unittest

import cv2
import numpy as np

import affordance
import box_scene
from server import Affordd, connect, run, scaled

BOX_SIZE_M = (0.12, 0.08, 0.05)
INTRINSICS = affordance.Intrinsics(box_scene.FX, box_scene.FY, box_scene.CX, box_scene.CY)


class ClientAgainstServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Affordd("--no-demo-models")
        cls.client = connect(cls.server.address)
        cls.dir = tempfile.mkdtemp(prefix="afford_python_test_")
        cls.box_path = os.path.join(cls.dir, "py_box.obj")
        with open(cls.box_path, "w") as f:
            f.write(box_scene.box_obj(BOX_SIZE_M))
        cls.box = cls.client.add_model(cls.box_path, category="box", scale_to_m=0.001, wait=True)
        cls.world_from_camera = box_scene.look_at([0.15, -0.55, 0.55], [0.0, 0.0, 0.03])
        cls.depth_mm, cls.world_from_box = box_scene.render(BOX_SIZE_M, 0.35, cls.world_from_camera)
        cls.depth_path = os.path.join(cls.dir, "box-depth.png")
        cv2.imwrite(cls.depth_path, cls.depth_mm)

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        cls.server.stop()

    def ctl(self, *args):
        result = run(os.environ["AFFORDCTL"], "--server", self.server.address, *args)
        self.assertEqual(result.returncode, 0, result.stderr)
        return result.stdout

    def test_models_lists_the_names_affordctl_lists(self):
        listed = json.loads(self.ctl("--json", "model", "list"))
        self.assertEqual(self.client.models(), [m["name"] for m in listed["models"]])
        self.assertEqual(self.client.models(), ["py_box"])
        self.assertEqual(self.client.models(category="no_such_category"), [])

    def test_added_model_is_ready_with_the_stable_poses_affordctl_shows(self):
        self.assertEqual(self.box.summary.recognition_views, "ready")
        shown = json.loads(self.ctl("--json", "model", "show", "py_box"))
        self.assertEqual(len(self.box.stable_poses), len(shown["stable_poses"]))
        self.assertEqual(self.box.summary.face_count, 12)  # six quads, triangulated
        # The most likely pose of a flat box rests on its largest face.
        self.assertAlmostEqual(abs(self.box.stable_poses[0].up[2]), 1.0, places=6)
        with open(self.box_path, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()
        self.assertEqual(shown["mesh_sha256"], digest)

    def test_recognize_finds_the_box_where_it_stands(self):
        answer = self.client.recognize(self.depth_mm, INTRINSICS)
        self.assertIsNotNone(answer.support_plane)
        self.assertEqual([o.model for o in answer.objects], ["py_box"])
        found = answer.objects[0]
        self.assertEqual(found.camera_from_object.shape, (4, 4))
        truth = np.linalg.inv(self.world_from_camera) @ self.world_from_box
        # The box's centre (5 cm tall): within 1 cm of where it was drawn.
        centre = np.array([0.0, 0.0, BOX_SIZE_M[2] / 2, 1.0])
        error_m = np.linalg.norm((found.camera_from_object @ centre - truth @ centre)[:3])
        self.assertLess(error_m, 0.01)
        self.assertTrue(found.has_stable_pose)
        up = self.box.stable_poses[found.stable_pose].up
        self.assertAlmostEqual(abs(up[2]), 1.0, places=6)
        self.assertEqual(sorted(found.affordances), sorted(affordance.AFFORDANCES))

    def test_recognize_answers_as_the_cli_does_on_the_same_file(self):
        answer = self.client.recognize(self.depth_mm, INTRINSICS)
        result = run(os.environ["AFFORD"], "--server", self.server.address, "--json", "recognize",
                     self.depth_path, "--fx", str(box_scene.FX), "--fy", str(box_scene.FY),
                     "--cx", str(box_scene.CX), "--cy", str(box_scene.CY), "--depth-scale", "1000")
        self.assertEqual(result.returncode, 0, result.stderr)
        cli = json.loads(result.stdout)
        self.assertEqual([o.model for o in answer.objects], [o["model"] for o in cli["objects"]])
        for mine, theirs in zip(answer.objects, cli["objects"]):
            np.testing.assert_allclose(mine.camera_from_object,
                                       np.array(theirs["camera_from_object"]), atol=1e-9)
            self.assertEqual(mine.stable_pose, theirs["stable_pose"])

    def test_metres_as_floats_find_the_same_box(self):
        metres = self.depth_mm.astype(np.float32) / 1000
        metres[self.depth_mm == 0] = np.nan
        answer = self.client.recognize(metres, INTRINSICS)
        self.assertEqual([o.model for o in answer.objects], ["py_box"])

    def test_a_stream_answers_every_frame_in_order_over_one_call(self):
        frames = [affordance.types.Frame(self.depth_mm, INTRINSICS, frame_id=10 + i)
                  for i in range(3)]
        answers = list(self.client.recognize_stream(frames))
        self.assertEqual([a.frame_id for a in answers], [10, 11, 12])
        self.assertEqual([[o.model for o in a.objects] for a in answers], [["py_box"]] * 3)

    def test_overlay_and_colour_travel(self):
        rgb = np.zeros(self.depth_mm.shape + (3,), np.uint8)
        rgb[..., 1] = 128
        answer = self.client.recognize(self.depth_mm, INTRINSICS, rgb, return_overlay=True)
        overlay = cv2.imdecode(np.frombuffer(answer.overlay_png, np.uint8), cv2.IMREAD_COLOR)
        self.assertEqual(overlay.shape, (box_scene.HEIGHT, box_scene.WIDTH, 3))
        # The box's mesh has no colours: nothing to compare them with.
        self.assertEqual([o.colour_agreement for o in answer.objects], [None])

    def test_convex_parts_are_on_unless_turned_off(self):
        on = self.client.recognize_request(self.depth_mm, INTRINSICS)
        self.assertFalse(on.options.HasField("convex_parts"))  # the server's default: on
        off = self.client.recognize_request(self.depth_mm, INTRINSICS, convex_parts=False)
        self.assertTrue(off.options.HasField("convex_parts"))
        self.assertFalse(off.options.convex_parts)
        # A lone box is whole either way.
        answer = self.client.recognize(self.depth_mm, INTRINSICS, convex_parts=False)
        self.assertEqual([o.model for o in answer.objects], ["py_box"])

    def test_a_colour_agreement_outside_0_to_1_is_refused(self):
        with self.assertRaises(affordance.AffordanceError) as raised:
            self.client.recognize(self.depth_mm, INTRINSICS, min_colour_agreement=2.0)
        self.assertEqual(raised.exception.code.name, "INVALID_ARGUMENT")
        self.assertIn("min_colour_agreement is 2", raised.exception.details)

    def test_unsure_answers_come_back_unknown_with_estimated_affordances(self):
        answer = self.client.recognize(self.depth_mm, INTRINSICS, min_confidence=1.0)
        self.assertEqual(answer.objects, [])
        self.assertEqual(len(answer.unknown_objects), 1)
        unknown = answer.unknown_objects[0]
        self.assertEqual(unknown.resembled_model, "py_box")
        self.assertEqual(sorted(unknown.affordances), sorted(affordance.AFFORDANCES))
        for name, estimate in unknown.affordances.items():
            self.assertEqual(estimate.source, "estimated", name)
            self.assertIn(estimate.state, ("available", "absent"), name)
            self.assertGreaterEqual(estimate.confidence, 0.5, name)
            self.assertLessEqual(estimate.confidence, 1.0, name)
        self.assertEqual(unknown.affordances["rollable"].state, "absent")
        self.assertAlmostEqual(unknown.height_m, BOX_SIZE_M[2], delta=0.01)

    def test_refusals_raise_with_the_status_code(self):
        with self.assertRaises(affordance.AffordanceError) as raised:
            self.client.model("no_such_model")
        self.assertEqual(raised.exception.code.name, "NOT_FOUND")
        # Intrinsics of another resolution: the principal point lies outside the image.
        with self.assertRaises(affordance.AffordanceError) as raised:
            self.client.recognize(self.depth_mm, (525, 525, 1000, 240))
        self.assertEqual(raised.exception.code.name, "INVALID_ARGUMENT")
        self.assertEqual(self.client.models(), ["py_box"])

    def test_the_example_script_prints_what_the_box_affords(self):
        example = os.path.join(os.path.dirname(__file__), "..", "..", "client", "python",
                               "examples", "recognize_png.py")
        overlay = os.path.join(self.dir, "overlay.png")
        result = run(sys.executable, example, self.depth_path, "--server", self.server.address,
                     "--fx", str(box_scene.FX), "--fy", str(box_scene.FY), "--cx",
                     str(box_scene.CX), "--cy", str(box_scene.CY), "--overlay", overlay,
                     "--timeout", str(scaled(30)))
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertRegex(result.stdout, r"^py_box: at \(")
        self.assertIn("  available: ", result.stdout)
        self.assertEqual(cv2.imread(overlay).shape, (box_scene.HEIGHT, box_scene.WIDTH, 3))

    def test_health_and_reflection_list_every_service(self):
        self.assertEqual(self.client.health(), "SERVING")
        self.assertEqual(self.client.services(), [
            "affordance.v1.ModelAdmin", "affordance.v1.Perception", "affordance.v1.Replication",
            "grpc.health.v1.Health",
            "grpc.reflection.v1alpha.ServerReflection"])


class ClientWithTokensTest(unittest.TestCase):
    def test_tokens_decide_what_a_caller_may_do(self):
        directory = tempfile.mkdtemp(prefix="afford_python_tokens_")
        tokens = os.path.join(directory, "tokens")
        with open(tokens, "w") as f:
            for role, token in (("admin", "admin-secret"), ("robot", "robot-secret")):
                f.write(f"{role} {hashlib.sha256(token.encode()).hexdigest()}\n")
        server = Affordd("--no-demo-models", "--tokens", tokens)
        try:
            anonymous = connect(server.address, token="")
            self.assertEqual(anonymous.health(), "SERVING")
            with self.assertRaises(affordance.AffordanceError) as raised:
                anonymous.models()
            self.assertEqual(raised.exception.code.name, "UNAUTHENTICATED")
            token_file = os.path.join(directory, "robot.token")
            with open(token_file, "w") as f:
                f.write("robot-secret\n")
            robot = connect(server.address, token_file=token_file)
            self.assertEqual(robot.models(), [])
            box = os.path.join(directory, "box.obj")
            with open(box, "w") as f:
                f.write(box_scene.box_obj(BOX_SIZE_M))
            with self.assertRaises(affordance.AffordanceError) as raised:
                robot.add_model(box, scale_to_m=0.001)
            self.assertEqual(raised.exception.code.name, "PERMISSION_DENIED")
            os.environ["AFFORD_TOKEN"] = "admin-secret"
            try:
                admin = connect(server.address)
            finally:
                del os.environ["AFFORD_TOKEN"]
            self.assertEqual(admin.add_model(box, scale_to_m=0.001).name, "box")
            self.assertEqual(robot.models(), ["box"])
        finally:
            server.stop()


if __name__ == "__main__":
    unittest.main()
