"""One writer, two read replicas and the real nginx of deploy/nginx/affordd-fleet.conf, all on
loopback: frames recognised through the balancer while a model is added on the writer, every
replica serving it within a stated time with no failed call, and the calls going on when a
replica stops. $AFFORDD names the binary; nginx is Debian's."""

import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import affordance
import box_scene

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy",
                                "nginx"))
import render  # noqa: E402  deploy/nginx/render.py
from server import Affordd, connect, scaled, wait_until

NGINX = shutil.which("nginx") or "/usr/sbin/nginx"
BOX_SIZE_M = (0.12, 0.08, 0.05)
INTRINSICS = affordance.Intrinsics(box_scene.FX, box_scene.FY, box_scene.CX, box_scene.CY)
# A model added on the writer is served by every replica within this (it is copied once its
# views are made: the views take ~3 s on this machine, a snapshot a second).
REPLICATION_LIMIT_S = 30


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def render_nginx_conf(directory: str, port: int, writer: str, replicas) -> str:
    """deploy/nginx/affordd-fleet.conf with these addresses, run unprivileged in `directory`."""
    path = os.path.join(directory, "nginx.conf")
    with open(path, "w") as f:
        f.write(render.render(f"127.0.0.1:{port}", writer, replicas, prefix=directory))
    return path


@unittest.skipUnless(os.path.exists(NGINX), "nginx is not installed (deploy/install-deps.sh)")
class FleetBehindNginxTest(unittest.TestCase):
    def setUp(self):
        self.servers = []
        self.directory = tempfile.mkdtemp(prefix="afford_fleet_")
        os.chmod(self.directory, 0o755)  # nginx's workers may run as another user
        self.writer = self.start("--no-demo-models")
        self.replicas = [self.start("--replica-of", self.writer.address) for _ in range(2)]
        self.port = free_port()
        conf = render_nginx_conf(self.directory, self.port, self.writer.address,
                                 [r.address for r in self.replicas])
        self.nginx = subprocess.Popen([NGINX, "-c", conf, "-p", self.directory],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.balancer = f"127.0.0.1:{self.port}"
        self.assertTrue(wait_until(lambda: self.healthy(self.balancer), 20),
                        "nginx did not come up")

    def tearDown(self):
        self.nginx.terminate()
        self.nginx.wait(10)
        for server in self.servers:
            server.stop()
        shutil.rmtree(self.directory, ignore_errors=True)

    def start(self, *flags):
        server = Affordd(*flags)
        self.servers.append(server)
        return server

    @staticmethod
    def healthy(address) -> bool:
        try:
            return connect(address).health(timeout=scaled(2)) == "SERVING"
        except affordance.AffordanceError:
            return False

    def test_replicas_serve_a_new_model_and_survive_one_stopping(self):
        depth_mm, _ = box_scene.render(BOX_SIZE_M, 0.35,
                                       box_scene.look_at([0.15, -0.55, 0.55], [0.0, 0.0, 0.03]))
        through_balancer = connect(self.balancer)
        stop = threading.Event()
        results = []  # (time, models found, or the error)

        def recognise_frames():
            for _ in range(5000):  # bounded: about 10 minutes at most
                if stop.is_set():
                    return
                try:
                    answer = through_balancer.recognize(depth_mm, INTRINSICS, timeout=scaled(30))
                    results.append((time.monotonic(), [o.model for o in answer.objects]))
                except affordance.AffordanceError as error:
                    results.append((time.monotonic(), error))
                time.sleep(0.05)

        robot = threading.Thread(target=recognise_frames)
        robot.start()
        try:
            # Written through the balancer: AddModel goes to the writer.
            box = os.path.join(self.directory, "py_box.obj")
            with open(box, "w") as f:
                f.write(box_scene.box_obj(BOX_SIZE_M))
            added_at = time.monotonic()
            self.assertEqual(through_balancer.add_model(box, scale_to_m=0.001).name, "py_box")
            replicas = [connect(r.address) for r in self.replicas]

            def serves_box(client):
                return [(s.name, s.recognition_views) for s in client.model_summaries()] == \
                    [("py_box", "ready")]

            for replica in replicas:
                self.assertTrue(wait_until(lambda: serves_box(replica), REPLICATION_LIMIT_S),
                                "a replica did not serve the new model in time")
            replicated_s = time.monotonic() - added_at
            print(f"both replicas served the new model {replicated_s:.1f} s after AddModel")
            # A replica refuses writes, naming the writer.
            with self.assertRaises(affordance.AffordanceError) as refused:
                replicas[0].delete_model("py_box")
            self.assertEqual(refused.exception.code.name, "FAILED_PRECONDITION")
            self.assertIn(self.writer.address, refused.exception.details)

            self.assertTrue(wait_until(
                lambda: len(results) > 0 and results[-1][1] == ["py_box"], 10))
            frames_before_stop = len(results)
            self.replicas[0].stop()  # SIGTERM: it drains and goes away
            stopped_at = time.monotonic()
            self.assertTrue(wait_until(
                lambda: len([r for r in results if r[0] > stopped_at + 1]) >= 20, 60))
        finally:
            stop.set()
            robot.join(60)
        failures = [r for r in results if isinstance(r[1], Exception)]
        self.assertEqual(failures, [])
        after_stop = [r[1] for r in results if r[0] > stopped_at + 1]
        self.assertEqual(after_stop, [["py_box"]] * len(after_stop))
        self.assertGreater(frames_before_stop, 0)
        print(f"{len(results)} frames through nginx, {len(after_stop)} after a replica stopped, "
              f"0 failed")


class ReplicaWithoutItsWriterTest(unittest.TestCase):
    def test_a_replica_serves_nothing_until_its_first_copy(self):
        replica = Affordd("--replica-of", f"127.0.0.1:{free_port()}")  # nobody listens there
        try:
            client = connect(replica.address)
            self.assertEqual(client.health(), "NOT_SERVING")
            with self.assertRaises(affordance.AffordanceError) as refused:
                client.models()
            self.assertEqual(refused.exception.code.name, "UNAVAILABLE")
            self.assertIn("not loaded a snapshot", refused.exception.details)
            status = client.server_status()
            self.assertEqual((status["role"], status["serving"], status["snapshot_version"]),
                             ("replica", False, 0))
        finally:
            replica.stop()


class ReplicaFromADirectoryTest(unittest.TestCase):
    def test_a_replica_follows_the_snapshots_a_writer_publishes(self):
        directory = tempfile.mkdtemp(prefix="afford_snapshots_")
        writer = Affordd("--no-demo-models", "--publish-snapshots", directory)
        replica = Affordd("--snapshots", directory)
        try:
            box = os.path.join(directory, "shelf_box.obj")
            with open(box, "w") as f:
                f.write(box_scene.box_obj(BOX_SIZE_M))
            connect(writer.address).add_model(box, scale_to_m=0.001, wait=True)
            follower = connect(replica.address)
            self.assertTrue(wait_until(
                lambda: [(s.name, s.recognition_views) for s in follower.model_summaries()]
                == [("shelf_box", "ready")], REPLICATION_LIMIT_S))
            with open(os.path.join(directory, "LATEST")) as f:
                published = int(f.read().split()[0])
            self.assertTrue(wait_until(
                lambda: follower.server_status()["snapshot_version"] == published, 10))
            status = follower.server_status()
            self.assertEqual((status["role"], status["writer"], status["models"],
                              status["serving"]), ("replica", directory, 1, True))
            health = subprocess.run([os.environ["AFFORDCTL"], "--server", replica.address,
                                     "health"], capture_output=True, text=True, timeout=scaled(30))
            self.assertEqual(health.returncode, 0, health.stderr)
            self.assertEqual(health.stdout,
                             f"SERVING  replica of {directory}, snapshot {published}, 1 models\n")
            mine = connect(writer.address).server_status()
            self.assertEqual((mine["role"], mine["snapshot_version"]), ("writer", published))
            # Old snapshots are pruned: at most three stay.
            snapshots = [n for n in os.listdir(directory) if re.match(r"affordd-\d+\.db$", n)]
            self.assertLessEqual(len(snapshots), 3)
        finally:
            replica.stop()
            writer.stop()
            shutil.rmtree(directory, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
