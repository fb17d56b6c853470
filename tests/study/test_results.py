"""Why a failed episode failed, from its record."""

from lilac.study.results import FAILURES, STILL_TICKS, failure, summary


def record(complete=False, frozen=0, path=None, object_end=(0.5, 0.2, 0.02)) -> dict:
    path = path if path is not None else [[0.3 + 0.001 * i, 0.0, 0.3] for i in range(STILL_TICKS + 20)]
    subtasks = {"reach": True, "grasp": complete, "transfer": complete, "complete": complete}
    return {
        "subtasks": subtasks,
        "frozen_ticks": frozen,
        "ee_path": path,
        "object_end": list(object_end),
        "steps": len(path) - 1,
        "corrections": 0,
        "misunderstood": 0,
        "correction_ticks": 0,
        "seconds_to_complete": 4.0 if complete else None,
        "safety_clips": 0,
        "safety_by_kind": {},
    }


def test_an_object_on_the_floor_is_why_the_episode_failed_whatever_the_hand_did_after():
    on_the_floor = (0.2, -0.6, -0.74)
    assert failure(record(object_end=on_the_floor)) == "off the desk"
    assert failure(record(frozen=STILL_TICKS, object_end=on_the_floor)) == "off the desk"
    still = [[0.4, 0.1, 0.2]] * (STILL_TICKS + 5)
    assert failure(record(path=still, object_end=on_the_floor)) == "off the desk"


def test_on_the_desk_a_failure_is_frozen_stalled_or_other():
    assert failure(record(complete=True, object_end=(0.2, -0.6, -0.74))) is None
    assert failure(record(frozen=STILL_TICKS)) == "frozen"
    assert failure(record(path=[[0.4, 0.1, 0.2]] * (STILL_TICKS + 5))) == "stalled"
    assert failure(record()) == "other"
    in_the_bin = (0.55, 0.3, 0.01)  # below its rim, still above the table top
    assert failure(record(object_end=in_the_bin)) == "other"
    older = record()
    del older["object_end"]  # episodes recorded before the object's end was kept
    assert failure(older) == "other"


def test_the_table_counts_each_kind_of_failure():
    records = [record(object_end=(0.2, -0.6, -0.74)), record(frozen=STILL_TICKS), record(), record(complete=True)]
    row = summary(records, max_seconds=6.0)
    assert row["failures"] == {"off the desk": 1, "frozen": 1, "stalled": 0, "other": 1}
    assert list(row["failures"]) == list(FAILURES)
