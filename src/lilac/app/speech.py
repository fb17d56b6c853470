"""Push-to-talk on the server: a page's clips heard off the event loop and off the control thread.

A clip is one binary WebSocket message (``messages``: at most ``MAX_AUDIO_BYTES``, rate-limited
like every message). The reader hands it here and goes back to the socket at once, so the stick
is never read later for it. Each page has one slot for a clip waiting to be heard: a clip that
arrives while one waits gets a "busy" reply and is dropped (a burst of clips costs at most one
transcription). Clips are heard one at a time, in one thread for the whole app (one model; the
machine's cores are the control loop's too), and the words chosen then go through
``Session.say``, exactly as typed words do, so the reply is the typed reply with what was heard
added (``speech``). A clip that is silent, noise, too long or not audio gets a reply saying so,
and nothing moves.
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor

from lilac.language.speech.audio import SpeechError
from lilac.language.speech.hearing import choose, prompt_for
from lilac.runtime.session import Session

WAITING = 1  # clips a page may have waiting while another is heard


class Listener:
    def __init__(self, session: Session, transcriber=None):
        self.session, self.transcriber = session, transcriber
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="lilac-speech") if transcriber else None
        self.queues: dict[object, asyncio.Queue] = {}
        self._prompt: tuple[object, str] | None = None  # (index, its prompt)

    @property
    def available(self) -> bool:
        return self.transcriber is not None

    def offer(self, client, audio: bytes) -> None:
        """From a page's reader (on the event loop): queue the clip, or answer at once why not."""
        queue = self.queues.get(client)
        if not self.available or queue is None:
            client.post(
                nothing("speech is off on this server (it needs lilac[speech]; or it was served with --no-speech)")
            )
        elif queue.full():
            client.post(nothing("busy: still hearing the last clip; say it again"))
        else:
            queue.put_nowait((audio, time.perf_counter()))

    def serve(self, client, controls):
        """The task hearing this page's clips, one at a time (its slot exists from this call on);
        ``controls()``: the page still controls the robot."""
        self.queues[client] = asyncio.Queue(WAITING)
        return self._serve(client, self.queues[client], controls)

    async def _serve(self, client, queue: asyncio.Queue, controls) -> None:
        try:
            while True:
                audio, received = await queue.get()
                if not controls():
                    client.post({"type": "error", "message": "watching: another page controls the robot"})
                    continue
                reply = await asyncio.get_running_loop().run_in_executor(self.pool, self.hear, audio, received)
                client.post(reply)
        finally:
            self.queues.pop(client, None)

    def hear(self, audio: bytes, received: float | None = None) -> dict:
        """A clip to the reply (in the speech thread): heard, chosen among its hypotheses, said."""
        received = time.perf_counter() if received is None else received
        index = self.session.policy.index
        try:
            heard = self.transcriber.transcribe(audio, self.prompt(index))
        except SpeechError as exc:
            return self._nothing(str(exc), received)
        if not heard.hypotheses:
            return self._nothing(heard.reason, received, heard.as_dict())
        words = choose(heard, index)
        reply = {"type": "reply", **self.session.say(words)}
        reply["speech"] = {**heard.as_dict(), "heard": words, "milliseconds": _since(received)}
        return reply

    def prompt(self, index) -> str:
        """The decoder's prompt for the policy in force (rebuilt when the condition changes)."""
        if self._prompt is None or self._prompt[0] is not index:
            self._prompt = (index, prompt_for(index))
        return self._prompt[1]

    def _nothing(self, reason: str, received: float, heard: dict | None = None) -> dict:
        self.session.messages.append(f"speech: {reason}")
        return nothing(reason, {**(heard or {}), "milliseconds": _since(received)})

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)


def nothing(reason: str, speech: dict | None = None) -> dict:
    """The reply to a clip that was not heard as words: refused, with the reason; nothing moved."""
    return {
        "type": "reply",
        "act": "none",
        "accepted": False,
        "text": "",
        "reason": reason,
        "suggestions": [],
        "speech": {"heard": "", **(speech or {})},
    }


def _since(start: float) -> float:
    return round(1000 * (time.perf_counter() - start), 1)
