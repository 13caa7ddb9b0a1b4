"""The agent process ends when it is told to or orphaned: SIGTERM, or the parent gone (here
while it waits for the run's services, which never come)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

from .util import golden

AGENT = "import platoon_agent as pa; pa.run(lambda s, p, r: pa.Control())"


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@unittest.skipUnless(sys.platform.startswith("linux"), "uses /proc")
class Ending(unittest.TestCase):
    def setUp(self) -> None:
        self.root = tempfile.mkdtemp(prefix="platoon-agent-test-")
        self.env = dict(
            os.environ,
            PLATOON_SCENARIO=golden()["scenario"],
            PLATOON_VEHICLE="3",
            PLATOON_IOX_PREFIX=f"pytest{os.getpid()}_",
            PLATOON_IOX_ROOT=self.root + "/",
            PLATOON_PROTOCOL="1",
            PLATOON_MODE="lockstep",
        )
        path = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        self.env["PYTHONPATH"] = path + os.pathsep + self.env.get("PYTHONPATH", "")

    def tearDown(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)
        # an agent ended by a signal leaves its node's management file in /dev/shm, outside
        # the run's root: nothing of the test may stay behind
        prefix = self.env["PLATOON_IOX_PREFIX"]
        for name in os.listdir("/dev/shm"):
            if name.startswith(prefix):
                try:
                    os.unlink(os.path.join("/dev/shm", name))
                except FileNotFoundError:
                    pass

    def test_sigterm_ends_the_agent_with_status_1(self) -> None:
        p = subprocess.Popen(
            [sys.executable, "-c", AGENT],
            env=self.env,
            stdin=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(1.0)  # it imports iceoryx2 and waits for the services
        self.assertIsNone(p.poll())
        p.send_signal(signal.SIGINT)  # ignored: the supervisor decides how a run ends
        time.sleep(0.2)
        self.assertIsNone(p.poll())
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=5)
        self.assertEqual(p.returncode, 1, err)
        self.assertIn("terminated by SIGTERM", err)

    def test_an_orphaned_agent_ends(self) -> None:
        parent = (
            "import subprocess, sys; "
            f"c = subprocess.Popen([sys.executable, '-c', {AGENT!r}], "
            "stdin=subprocess.DEVNULL, stderr=subprocess.DEVNULL); print(c.pid, flush=True); "
            "import time; time.sleep(1.5)"
        )
        out = subprocess.run(
            [sys.executable, "-c", parent], env=self.env, capture_output=True, text=True
        )
        child = int(out.stdout.split()[0])
        give_up = time.monotonic() + 5
        while alive(child) and time.monotonic() < give_up:
            time.sleep(0.05)
        if alive(child):
            os.kill(child, signal.SIGKILL)
            self.fail("the orphaned agent did not end")


if __name__ == "__main__":
    unittest.main()
