"""``lilac data view``: the episode page holds its language and plots; in Chromium it scrubs the video."""

import html
import shutil
from pathlib import Path

import pytest

from lilac.commands.data import ViewArgs, run_view
from lilac.data.dataset import load
from lilac.data.view import write_view

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def test_page_shows_the_episodes_utterances_and_events(tiny_dataset, tmp_path):
    data = load(tiny_dataset)
    row = next(r for r in data.episodes if r["source"] == "correction")
    (event,) = data.events(row)
    page = write_view(tiny_dataset, row["episode_index"], tmp_path / "ep.html").read_text()
    assert html.escape(event["utterance"]) in page and event["kind"] in page
    assert page.count('<svg class="plot"') >= 8  # band, actions (3), pose (2), gripper, joints
    assert "<video" not in page  # no cameras in this dataset
    assert f'"utterances": ["{event["utterance"]}"' in page
    with pytest.raises(ValueError, match="no committed episode 999"):
        write_view(tiny_dataset, 999, tmp_path / "x.html")


def test_command_writes_into_the_dataset_by_default(tiny_dataset, capsys):
    assert run_view(ViewArgs(tiny_dataset, episode=1)) == 0
    out = tiny_dataset / "meta" / "view" / "episode-000001.html"
    assert str(out) in capsys.readouterr().out and out.stat().st_size > 10_000
    shutil.rmtree(out.parent)


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_page_in_chromium_plays_the_video_and_scrubs_it_from_a_plot(camera_dataset, tmp_path):
    from playwright.sync_api import sync_playwright

    page_path = write_view(camera_dataset, 0, tmp_path / "ep0.html")
    length = load(camera_dataset).episodes[0]["length"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"], headless=True)
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        page.goto(page_path.as_uri())
        page.wait_for_function("document.querySelector('video').readyState >= 2", timeout=10_000)
        assert page.evaluate("document.querySelector('video').videoWidth") == 64  # Chromium decoded the H.264
        plot = page.locator("svg.plot").nth(3)
        plot.scroll_into_view_if_needed()
        box = plot.bounding_box()
        page.mouse.move(box["x"] + box["width"] * 0.75, box["y"] + box["height"] / 2)
        page.wait_for_function("document.body.dataset.frame > 0", timeout=5_000)
        frame = int(page.evaluate("document.body.dataset.frame"))
        assert abs(frame - 0.75 * (length - 1)) <= 0.06 * length
        assert abs(page.evaluate("document.querySelector('video').currentTime") - (frame + 0.5) / 10) < 1e-3
        assert page.locator("#readout").inner_text().startswith(f"frame {frame}")
        browser.close()
