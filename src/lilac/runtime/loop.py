"""A fixed-rate control loop on its own thread: ``step`` runs every 1/hz seconds, whatever clients do.

Deadlines are absolute (start + k / hz), so one slow tick does not shift every later one; a tick
that overruns a whole period skips the missed deadlines instead of bursting to catch up (a robot
must not make up lost time by moving faster). Period and duration of every tick are kept for the
benchmark and for the page's status line.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np


class ControlLoop:
    def __init__(
        self,
        step: Callable[[], None],
        hz: float = 10.0,
        on_error: Callable[[Exception], None] | None = None,
        after_tick: Callable[[], None] | None = None,
    ):
        self.step, self.period = step, 1.0 / hz
        self.on_error, self.after_tick = on_error, after_tick
        self.periods: deque[float] = deque(maxlen=3000)
        self.durations: deque[float] = deque(maxlen=3000)
        self.skipped = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="lilac-control", daemon=True)
            self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        start = time.perf_counter()
        k, last = 0, None
        while not self._stop.is_set():
            began = time.perf_counter()
            if last is not None:
                self.periods.append(began - last)
            last = began
            try:
                self.step()
                if self.after_tick:
                    self.after_tick()
            except Exception as exc:  # a failing tick must not kill the loop that holds the robot
                if self.on_error:
                    self.on_error(exc)
            self.durations.append(time.perf_counter() - began)
            k += 1
            deadline = start + k * self.period
            now = time.perf_counter()
            if now > deadline:  # overran: skip to the next deadline still ahead
                missed = int((now - deadline) / self.period) + 1
                self.skipped += missed
                k += missed
                deadline = start + k * self.period
            self._stop.wait(max(0.0, deadline - time.perf_counter()))

    def reset_stats(self) -> None:
        """Forget the timings so far (a benchmark's warm-up)."""
        self.periods.clear()
        self.durations.clear()
        self.skipped = 0

    def stats(self) -> dict:
        """Median and p99 tick period and duration so far, in milliseconds."""
        periods, durations = np.asarray(self.periods) * 1e3, np.asarray(self.durations) * 1e3
        if len(periods) == 0 or len(durations) == 0:  # (just after reset_stats, mid-tick)
            return {"ticks": len(durations), "skipped": self.skipped}
        return {
            "ticks": len(durations),
            "skipped": self.skipped,
            "period_ms_median": round(float(np.median(periods)), 2),
            "period_ms_p99": round(float(np.percentile(periods, 99)), 2),
            "duration_ms_median": round(float(np.median(durations)), 2),
            "duration_ms_p99": round(float(np.percentile(durations, 99)), 2),
        }
