"""Push-to-talk on the real app: espeak-ng clips over the WebSocket, heard by the bundled Whisper."""

import asyncio
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from lilac.app.messages import MAX_AUDIO_BYTES
from lilac.language.speech.audio import RATE, wav_bytes
from lilac.language.speech.synth import Rendition, speak
from tests.app_fixtures import CHROMIUM, FLAGS, Page, app_policies, serving, wait_for

pytest.importorskip("faster_whisper")
pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed")


@pytest.fixture(scope="module")
def speech_server(tiny_runs, encoder, tmp_path_factory):
    """The app with push-to-talk: LILAC and LILA on the tiny runs, the bundled Whisper tiny.en."""
    from lilac.app.server import AppConfig, create_app
    from lilac.language.speech.transcriber import Transcriber
    from lilac.runtime.session import Session

    session = Session(app_policies(tiny_runs, encoder))
    record = tmp_path_factory.mktemp("recorded") / "data"
    app = create_app(session, record, AppConfig(width=160, height=120), transcriber=Transcriber())
    with serving(app) as served:
        yield served


def spoken(text: str, voice: str = "en-us") -> bytes:
    return wav_bytes(speak(text, Rendition(voice, 160)))


def directional(session) -> str:
    return next(e.text for e in session.policy.index.exemplars if e.kind == "directional")


def instruct(session) -> None:
    session.reset("open-drawer", 4, "lilac")
    text = next(e.text for e in session.policy.index.exemplars if e.meaning == "open-drawer")
    assert session.say(text)["accepted"]


def test_a_spoken_correction_gets_the_typed_reply_while_the_stick_keeps_working(speech_server):
    session = speech_server["app"].state.session
    instruct(session)
    words = directional(session)
    typed = session.policy.index.match(words)

    async def scenario():
        async with Page.open(speech_server) as page:
            assert (await page.next("hello"))["speech"] is True
            applied_before = session.snapshot()["applied_input"]
            await page.send(spoken(words))
            seq, sent = 10_000, time.monotonic()
            reply = None
            while reply is None:  # the stick goes on every 50 ms while the clip is heard
                seq += 1
                await page.send({"type": "input", "z": [0.0, 0.8], "seq": seq})
                try:
                    reply = await page.next("reply", timeout=0.05)
                except TimeoutError:
                    pass
            heard_seconds = time.monotonic() - sent
            return reply, heard_seconds, session.snapshot()["applied_input"] - applied_before

    reply, heard_seconds, applied = asyncio.run(scenario())
    assert reply["speech"]["heard"] and reply["accepted"], reply
    assert (reply["act"], reply["exemplar"]) == (typed.act, typed.exemplar)
    assert session.snapshot()["stack"] == [reply["text"]]
    # The stick's inputs were applied while the clip was heard: some of them on nearly every tick.
    assert applied > 0.5 * heard_seconds * 10, f"{applied} inputs applied in {heard_seconds:.2f} s"
    assert max(list(session.input_delays)[-5:]) < 0.3


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_a_correction_spoken_into_chromiums_microphone_while_steering(speech_server, tmp_path):
    """The page's own push-to-talk: Chromium's fake microphone plays an espeak-ng WAV (a synthetic
    voice, not a person) while T and an arrow key are held; the clip goes over the page's socket."""
    from playwright.sync_api import sync_playwright

    session = speech_server["app"].state.session
    instruct(session)
    words = directional(session)
    typed = session.policy.index.match(words)
    voice = speak(words, Rendition("en-us", 160, lead_seconds=0.6, tail_seconds=0.0))
    # Long silence after the words: Chromium loops the file, and the key is let go well before it does.
    (tmp_path / "voice.wav").write_bytes(wav_bytes(np.concatenate([voice, np.zeros(8 * RATE, np.float32)])))
    microphone = [
        "--use-fake-ui-for-media-stream",
        "--use-fake-device-for-media-stream",
        f"--use-file-for-fake-audio-capture={tmp_path / 'voice.wav'}",
    ]

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS + microphone, headless=True)
        context = browser.new_context(permissions=["microphone"])
        page = context.new_page()
        page.goto(speech_server["url"])
        role = "document.getElementById('role').textContent"
        wait_for(page, lambda: "control" in page.evaluate(role), timeout=30, what="control")
        state = lambda: page.evaluate("window.lilacState")  # noqa: E731
        wait_for(page, lambda: state() and state()["instruction"], what="the instruction")
        base_axes = np.array(state()["axes"])
        page.click("#view")  # focus leaves the text box: keys steer and talk
        before = np.array(state()["ee"])
        page.keyboard.down("ArrowUp")
        page.keyboard.down("t")
        wait_for(page, lambda: page.evaluate("window.lilacSpeech.phase") == "listening", what="listening")
        page.wait_for_timeout(1000 * voice.size / RATE + 400)
        page.keyboard.up("t")
        reply = wait_for(page, lambda: page.evaluate("window.lilacSpeech.reply"), timeout=30, what="the reply")
        page.keyboard.up("ArrowUp")
        moved = np.linalg.norm(np.array(state()["ee"]) - before)
        shown = page.evaluate("document.getElementById('speech-status').textContent")
        axes = np.array(wait_for(page, lambda: len(state()["stack"]) == 1 and state()["axes"], what="the new axes"))
        browser.close()

    assert reply["speech"]["heard"] and reply["accepted"], reply
    assert (reply["act"], reply["exemplar"]) == (typed.act, typed.exemplar), reply
    assert reply["speech"]["heard"] in shown and typed.exemplar in shown
    assert session.snapshot()["stack"] == [reply["text"]]
    assert np.abs(axes - base_axes).max() > 0.1 * np.abs(base_axes).max(), "the spoken correction left the space"
    assert moved > 0.002, f"the stick moved the hand only {moved:.4f} m while the person spoke"


def test_bad_audio_gets_a_reason_and_moves_nothing(speech_server):
    session = speech_server["app"].state.session
    instruct(session)
    rng = np.random.default_rng(1)
    cases = [
        (wav_bytes(np.zeros(RATE, np.float32)), "heard nothing"),
        (wav_bytes(np.clip(0.3 * rng.standard_normal(2 * RATE), -1, 1).astype(np.float32)), "heard nothing"),
        (wav_bytes(0.1 * np.sin(np.arange(9 * RATE) / 7).astype(np.float32)), "too long"),
        (b"OggS" + bytes(rng.integers(0, 256, 3000, dtype=np.uint8)), "does not decode"),
        (b"", "empty"),
    ]

    async def scenario():
        async with Page.open(speech_server) as page:
            await page.next("hello")
            ticks, start = session.tick_count, time.monotonic()
            for clip, why in cases:
                await page.send(clip)
                reply = await page.next("reply", timeout=30)
                assert reply["accepted"] is False and why in reply["reason"], (why, reply)
                assert reply["speech"]["heard"] == "" and session.policy.stack == []
            await asyncio.sleep(0.3)
            ran = (session.tick_count - ticks) / (10 * (time.monotonic() - start))
            assert ran > 0.7, f"the loop ran {ran:.0%} of its ticks"
            assert (await page.next("state"))["type"] == "state"  # the server is alive and serving

    asyncio.run(scenario())


def test_a_burst_of_clips_costs_one_transcription_and_keeps_the_page(speech_server):
    session = speech_server["app"].state.session
    instruct(session)
    clip = spoken("up")

    async def scenario():
        async with Page.open(speech_server) as page:
            await page.next("hello")
            for _ in range(6):
                await page.send(clip)
            replies = [await page.next("reply", timeout=60) for _ in range(6)]
            busy = [r for r in replies if "busy" in r["reason"]]
            heard = [r for r in replies if r["speech"]["heard"]]
            assert len(busy) >= 3 and 1 <= len(heard) <= 2, [r["reason"] or r["speech"]["heard"] for r in replies]
            assert not await page.closed(timeout=0.5)
            for _ in range(20):  # far past the burst: the connection is closed, the server lives on
                await page.send(clip)
            assert await page.closed()
        async with Page.open(speech_server) as page:
            assert (await page.next("hello"))["role"] == "controller"

    asyncio.run(scenario())


def test_oversized_clips_close_the_connection_and_servers_without_speech_say_so(speech_server, app_server):
    async def scenario():
        async with Page.open(speech_server, max_size=None) as page:
            await page.next("hello")
            await page.send(bytes(MAX_AUDIO_BYTES + 1))
            assert await page.closed()
        async with Page.open(app_server) as page:
            assert (await page.next("hello"))["speech"] is False
            await page.send(spoken("up"))
            reply = await page.next("reply")
            assert reply["accepted"] is False and "speech is off" in reply["reason"]

    asyncio.run(scenario())
