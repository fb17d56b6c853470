"""The person's frame end to end: a named direction moves the hand along the person's direction."""

import pytest

from lilac.runtime.policy import Policy
from lilac.study.frames import frame_cosines


@pytest.fixture(scope="module")
def lilac(tiny_runs, encoder):
    return Policy.load(tiny_runs / "lilac", encoder=encoder)


def test_view_yaw_remaps_a_directional_correction_and_keeps_what_was_said(lilac):
    lilac.view_yaw = 180.0
    try:
        lilac.say("open the drawer")
        m = lilac.say("go right")
        assert m.accepted and m.meaning == "left" and m.spoken_meaning == "right"
        assert lilac.stack[-1].exemplar in {e.text for e in lilac.index.exemplars if e.meaning == "left"}
        assert lilac.say("no, the other way").accepted and lilac.stack[-1].meaning == "right"
    finally:
        lilac.view_yaw = 0.0


def test_the_operator_gets_the_motion_it_means_from_every_side(lilac, sim):
    report = frame_cosines(lilac, sim, stances=(0.0, 180.0), seeds=(0,), ticks=3)
    for stance in ("0", "180"):
        assert report[stance]["not_understood"] <= 2, report
        cosines = [c for cs in report[stance]["cosines"].values() for c in cs if c == c]
        assert sum(c > 0 for c in cosines) >= len(cosines) - 1, report  # a tiny run: the sign, not 0.9
