"""Site files: round trip, state names, and one clear line for every malformed file."""

import json

import pytest

from lilac.robot.site import SiteError, load_site, new_site, save_site, site_state_names


def test_a_site_round_trips_and_names_its_state(tmp_path):
    site = new_site(["blue_marker", "red_cup"]).with_position("blue_marker", [0.5, 0.2, 0.05])
    assert site.unregistered() == ["red_cup"]
    site = site.with_position("red_cup", [0.6, -0.1, 0.04])
    path = save_site(site, tmp_path / "site.json")
    again = load_site(path)
    assert again.objects == site.objects and again.robot_type == "fr3"
    names = site_state_names(again)
    assert names[:7] == tuple(f"joint{i}" for i in range(1, 8)) and names[-3:] == (
        "red_cup_x",
        "red_cup_y",
        "red_cup_z",
    )
    assert len(names) == 14 + 3 * 2
    assert again.objects[0].noun == "marker"


@pytest.mark.parametrize(
    "content, message",
    [
        ("not json", "not a readable JSON"),
        ("[]", "JSON object with an 'objects' list"),
        ('{"objects": [{"name": "Blue Marker"}]}', "lower case"),
        ('{"objects": [{"name": "cup", "position": [0, 1]}]}', "three finite numbers"),
        ('{"objects": [{"name": "cup", "position": [0, 1, NaN]}]}', "three finite numbers"),
        ('{"objects": [{"name": "cup"}, {"name": "cup"}]}', "listed twice"),
        ('{"objects": [], "robot_type": "ur5"}', "robot_type"),
        ('{"objects": [], "tablecloth": 1}', "unknown field"),
        ('{"objects": [], "workspace_low": [1, 1, 1], "workspace_high": [0, 0, 0]}', "below workspace_high"),
    ],
)
def test_malformed_sites_get_one_line(tmp_path, content, message):
    path = tmp_path / "site.json"
    path.write_text(content)
    with pytest.raises(SiteError, match=message) as info:
        load_site(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_missing_site_says_how_to_make_one(tmp_path):
    with pytest.raises(SiteError, match="lilac robot register"):
        load_site(tmp_path / "nowhere.json")


def test_saving_keeps_the_old_file_until_the_new_one_is_complete(tmp_path):
    path = save_site(new_site(["cup"]), tmp_path / "site.json")
    before = path.read_text()
    with pytest.raises(TypeError):
        save_site(new_site(["cup"]).with_position("cup", [0, 0, 0]).__class__(objects=(object(),)), path)
    assert path.read_text() == before and json.loads(before)["objects"][0]["name"] == "cup"
    assert [p.name for p in tmp_path.iterdir()] == ["site.json"]
