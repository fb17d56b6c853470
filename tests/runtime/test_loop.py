import time

from lilac.runtime.loop import ControlLoop


def test_loop_runs_at_its_rate_survives_errors_and_stops():
    calls, errors = [], []

    def step():
        calls.append(time.perf_counter())
        if len(calls) == 3:
            raise RuntimeError("one bad tick")

    loop = ControlLoop(step, hz=50.0, on_error=errors.append)
    loop.start()
    time.sleep(0.5)
    loop.stop()
    assert not loop.running and len(errors) == 1
    assert 15 <= len(calls) <= 30  # 25 expected; a loaded machine may be late, never early
    stats = loop.stats()
    assert stats["ticks"] == len(calls) and 15 < stats["period_ms_median"] < 30
    count = len(calls)
    time.sleep(0.1)
    assert len(calls) == count  # stopped means stopped


def test_an_overrun_skips_deadlines_instead_of_bursting():
    calls = []

    def slow_first():
        calls.append(time.perf_counter())
        if len(calls) == 1:
            time.sleep(0.25)

    loop = ControlLoop(slow_first, hz=20.0)
    loop.start()
    time.sleep(0.6)
    loop.stop()
    gaps = [b - a for a, b in zip(calls[1:], calls[2:], strict=False)]
    assert loop.skipped >= 4 and min(gaps) > 0.03  # no catch-up burst after the slow tick
