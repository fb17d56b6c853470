import json

import pytest

from lilac.world.sim import STATE_OBJECTS
from lilac.world.vocabulary import DESK_OBJECTS, SceneObject, desk_objects, objects_from_dicts


def test_the_desk_names_every_state_object_and_its_fixtures():
    names = {o.name for o in desk_objects()}
    assert set(STATE_OBJECTS) - {"marbles"} <= names | {"marbles"}
    assert {"trash_bin", "pen_shelf", "cabinet", "drawer", "bookshelf", "bowl", "tin_holder"} <= names
    assert all(o.anchor in STATE_OBJECTS for o in DESK_OBJECTS if o.at)


def test_scene_objects_round_trip_through_json():
    raw = json.loads(json.dumps([o.as_dict() for o in DESK_OBJECTS]))
    assert objects_from_dicts(raw) == DESK_OBJECTS


@pytest.mark.parametrize(
    "entry, problem",
    [
        ({"name": "cup"}, "needs a non-empty 'name' and 'noun'"),
        ({"name": "cup", "noun": "cup", "synonyms": "mug"}, "'synonyms' must be a list"),
        ({"name": "cup", "noun": "cup", "size": 3}, "unknown field"),
        ({"name": "cup", "noun": "cup", "colour": 3}, "'colour' must be a word"),
        ("cup", "must be a JSON object"),
    ],
)
def test_a_bad_site_entry_gets_a_clear_error(entry, problem):
    with pytest.raises(ValueError, match=problem):
        SceneObject.from_dict(entry)


def test_duplicate_or_empty_object_lists_are_refused():
    with pytest.raises(ValueError, match="duplicate name 'cup'"):
        objects_from_dicts([{"name": "cup", "noun": "cup"}, {"name": "cup", "noun": "mug"}])
    with pytest.raises(ValueError, match="non-empty list"):
        objects_from_dicts([])
