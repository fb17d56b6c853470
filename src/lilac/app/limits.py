"""What keeps a client from stalling the server or steering it with stale input.

- ``RateLimiter``: a token bucket per message type and connection; a connection that sends faster
  than ``MESSAGE_RATES`` allows (beyond a burst) is closed. The page sends the stick 20 times a
  second and the rest when a person clicks, so the limits are far above any page's needs.
- ``LoopMonitor``: a heartbeat on the event loop that measures how late it runs. A message read
  while the loop is (or just was) stalled may have waited unread for as long as the stall; the
  monitor says how long at least, and the server dates each input that much earlier, so the
  session's watchdog sees the input as old as it may be, never fresher.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque

# type -> (messages per second, burst): more than the burst beyond the rate closes the connection
MESSAGE_RATES = {
    "input": (40.0, 100),  # the page sends 20 a second; the burst absorbs a network hiccup's backlog
    "pong": (10.0, 20),
    "say": (4.0, 10),
    "gripper": (10.0, 20),
    "pop": (10.0, 20),
    "reset": (2.0, 6),
    "record": (1.0, 4),
    "speech": (2.0, 8),  # push-to-talk clips; a page sends one per key press (extra ones get "busy")
    # the human study's page: a click per step, a survey's answers; the burst stays within the
    # requests a page may have waiting (clients.COMMANDS_WAITING), so a flood is refused by its rate
    # however fast the worker drains them
    "study": (5.0, 16),
    "view": (10.0, 30),  # the page sends its camera's yaw at most 4 times a second while it orbits
    "frames": (2.0, 6),
}


class RateLimiter:
    """Token buckets, one per message type, for one connection."""

    def __init__(self, rates: dict[str, tuple[float, int]] = MESSAGE_RATES, clock=time.monotonic):
        self.rates, self.clock = rates, clock
        self._buckets: dict[str, tuple[float, float]] = {}  # type -> (tokens, when counted)

    def allow(self, kind: str) -> bool:
        """Take one token for a message of ``kind``; False when its bucket is empty."""
        rate, burst = self.rates[kind]
        now = self.clock()
        tokens, then = self._buckets.get(kind, (float(burst), now))
        tokens = min(float(burst), tokens + (now - then) * rate)
        if tokens < 1.0:
            self._buckets[kind] = (tokens, now)
            return False
        self._buckets[kind] = (tokens - 1.0, now)
        return True

    def describe(self, kind: str) -> str:
        rate, burst = self.rates[kind]
        return f"more than {rate:g} {kind} messages a second (burst {burst})"


class LoopMonitor:
    """How late the event loop runs: a heartbeat every ``beat`` seconds records its own lateness."""

    def __init__(self, beat: float = 0.02, window: float = 0.5):
        self.beat, self.window = beat, window
        self.last_beat = time.monotonic()
        self.recent_lag = 0.0  # the worst lateness in the last ``window`` seconds
        self.lags: deque[float] = deque(maxlen=3000)  # every beat's lateness (s), for the benchmark
        self._recent: deque[tuple[float, float]] = deque()

    async def run(self) -> None:
        while True:
            due = time.monotonic() + self.beat
            await asyncio.sleep(self.beat)
            now = time.monotonic()
            lag = max(0.0, now - due)
            self.last_beat = now
            self.lags.append(lag)
            self._recent.append((now, lag))
            while self._recent and self._recent[0][0] < now - self.window:
                self._recent.popleft()
            self.recent_lag = max(lag for _, lag in self._recent)

    def max_unread_wait(self) -> float:
        """How long a message read now may have waited unread: the loop's recent worst stall,
        or the time since the heartbeat last ran if that is longer (a stall still going on)."""
        return max(self.recent_lag, time.monotonic() - self.last_beat - self.beat)
