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


class Terminal:
    """A command run on a pseudo-terminal, driven as a person types: ``expect`` what it prints,
    ``type`` keys (Ctrl-C is "\\x03"); the terminal's line discipline turns that into SIGINT."""

    def __init__(self, argv: list[str], env: dict | None = None):
        import os
        import pty
        import signal

        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # the child: the pty is its controlling terminal
            # As a person's shell starts it: a signal this test process blocks or ignores (left so by
            # a library or an earlier test) would otherwise reach the command, and Ctrl-C do nothing.
            signal.pthread_sigmask(signal.SIG_SETMASK, [])
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            os.execvpe(argv[0], argv, env or os.environ)
        self.output = ""
        self._seen = 0
        self._lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        import os

        while True:
            try:
                data = os.read(self.fd, 4096)
            except OSError:  # the child closed the terminal
                return
            if not data:
                return
            with self._lock:
                self.output += data.decode("utf-8", "replace")

    def expect(self, text: str, timeout: float = 60.0) -> str:
        """Wait until ``text`` is printed after what was expected last; what came before it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                at = self.output.find(text, self._seen)
                if at >= 0:
                    before, self._seen = self.output[self._seen : at], at + len(text)
                    return before
            time.sleep(0.02)
        raise AssertionError(f"the terminal never showed {text!r}; it shows: {self.output[-800:]!r}")

    def type(self, keys: str, pause: float = 0.0) -> None:
        import os

        for key in keys:
            os.write(self.fd, key.encode())
            if pause:
                time.sleep(pause)

    def wait(self, timeout: float = 60.0) -> int:
        """The exit code (a signal as 128 + its number)."""
        import os

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                time.sleep(0.1)  # the reader takes the last output
                return os.waitstatus_to_exitcode(status) if os.WIFEXITED(status) else 128 + os.WTERMSIG(status)
            time.sleep(0.05)
        os.kill(self.pid, 9)
        raise AssertionError(f"the command did not end; it shows: {self.output[-800:]!r}")
