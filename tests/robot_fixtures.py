import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

FRANKY_SIM = Path(sys.executable).parent / "franky-sim"


class FrankySim:
    """A franky-sim server (a simulated FR3 over the libfranka protocol) on its own loopback address."""

    def __init__(self):
        pytest.importorskip("franky", reason="the franka tests need lilac[franka] (franky-control, franky-sim)")
        self.host = f"127.{random.randint(1, 254)}.{random.randint(1, 254)}.{random.randint(2, 254)}"
        cmd = [str(FRANKY_SIM), "--simulator", "mujoco", "--hostname", self.host]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        ready = threading.Event()
        self.output: list[str] = []

        def read() -> None:
            for line in self.proc.stdout:
                self.output.append(line)
                if "Connect to the server" in line:
                    ready.set()

        threading.Thread(target=read, daemon=True).start()
        if not ready.wait(60):
            self.kill()
            raise RuntimeError(f"franky-sim did not start: {''.join(self.output)[-500:]}")

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)


@pytest.fixture(scope="module")
def franky_sim():
    """A fresh franky-sim per test module, killed at its end."""
    sim = FrankySim()
    yield sim
    sim.kill()


def wait_until(predicate, timeout: float, period: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return predicate()
