"""Starts the real affordd on 127.0.0.1:0 with a temporary database, for the Python tests."""

import os
import select
import shutil
import subprocess
import tempfile
import time

import affordance

# The waits here are for a plain build; a sanitizer build runs many times slower and multiplies
# them (tests/CMakeLists.txt sets the factor, tests/testing/time_scale.h says why).
TIME_SCALE = int(os.environ.get("AFFORD_TEST_TIME_SCALE", "1"))


def scaled(seconds: float) -> float:
    return seconds * TIME_SCALE


def connect(address: str, **options) -> "affordance.Client":
    """affordance.connect, pinging as slowly as the build is slow (as the C++ harness does)."""
    options.setdefault("keepalive_s", min(30 * TIME_SCALE, 3600))
    return affordance.connect(address, **options)


class Affordd:
    """The affordd binary named by $AFFORDD, listening on a free loopback port."""

    def __init__(self, *flags: str):
        self.dir = tempfile.mkdtemp(prefix="afford_python_")
        self.stderr_path = os.path.join(self.dir, "affordd.err")
        # The server drops a connection whose ping is answered late; a sanitizer build is slow.
        keepalive = (["--keepalive-s", str(20 * TIME_SCALE)]
                     if TIME_SCALE > 1 and "--keepalive-s" not in flags else [])
        with open(self.stderr_path, "wb") as log:
            self.process = subprocess.Popen(
                [os.environ["AFFORDD"], "--listen", "127.0.0.1:0", "--db",
                 os.path.join(self.dir, "models.db"), *keepalive, *flags],
                stdout=subprocess.PIPE, stderr=log, text=True)
        ready, _, _ = select.select([self.process.stdout], [], [], scaled(30))
        line = self.process.stdout.readline() if ready else ""
        if "listening on" not in line:
            self.stop()
            raise RuntimeError(f"affordd did not start: {line!r} {self.stderr()}")
        self.address = line.split()[-1]

    def stderr(self) -> str:
        with open(self.stderr_path, encoding="utf-8", errors="replace") as f:
            return f.read()

    def stop(self) -> None:
        self.process.stdout.close()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(scaled(20))
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(*command: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, timeout=scaled(timeout))


def wait_until(predicate, timeout_s: float, poll_s: float = 0.2) -> bool:
    deadline = time.monotonic() + scaled(timeout_s)
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()
