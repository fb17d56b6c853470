"""Synthetic speech for the speech test set and the study: espeak-ng voices, speeds and noise.

Synthetic voices are not people: espeak-ng is a formant synthesiser, far more regular than any
person (and in places less intelligible). Numbers measured on it say how the pipeline copes with
the words and with noise, not how it copes with accents, hesitations, or a real room.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import asdict, dataclass

import numpy as np

from lilac.language.speech.audio import RATE, SpeechError, decode

VOICES = ("en-us", "en-gb", "en-us+f3", "en-gb-scotland", "en-us+m3", "en-gb+f2")
"""espeak-ng voices (language + variant): US and British men and women, a Scottish accent."""
SPEEDS = (130, 160, 190)  # words per minute (espeak-ng's default is 175)
NOISE_SNR_DB = (None, 20.0, 10.0)  # pink noise mixed in at this signal-to-noise ratio (None: clean)
MAX_SPOKEN_SECONDS = 30.0


@dataclass(frozen=True)
class Rendition:
    """How one utterance is spoken: the voice, its speed, the noise, the silence around it."""

    voice: str = "en-us"
    speed: int = 160
    snr_db: float | None = None
    lead_seconds: float = 0.3  # silence before the words: the key is pressed, then one speaks
    tail_seconds: float = 0.2
    noise_seed: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def draw(rng: np.random.Generator) -> Rendition:
    """A rendition drawn evenly from the voices, speeds and noise levels."""
    return Rendition(
        voice=VOICES[int(rng.integers(len(VOICES)))],
        speed=int(SPEEDS[int(rng.integers(len(SPEEDS)))]),
        snr_db=NOISE_SNR_DB[int(rng.integers(len(NOISE_SNR_DB)))],
        lead_seconds=round(float(rng.uniform(0.15, 0.5)), 3),
        tail_seconds=round(float(rng.uniform(0.1, 0.4)), 3),
        noise_seed=int(rng.integers(2**31)),
    )


def espeak() -> str:
    found = shutil.which("espeak-ng")
    if found is None:
        raise SpeechError("espeak-ng is not installed (apt-get install espeak-ng; see scripts/system-deps.sh)")
    return found


def speak(text: str, rendition: Rendition = Rendition()) -> np.ndarray:
    """``text`` spoken by espeak-ng as ``rendition`` says, as float samples at ``RATE``."""
    if not text.strip():
        raise SpeechError("nothing to say")
    command = [espeak(), "-v", rendition.voice, "-s", str(rendition.speed), "--stdout", "--", text]
    try:
        done = subprocess.run(command, capture_output=True, timeout=30, check=True)
    except subprocess.CalledProcessError as exc:
        raise SpeechError(f"espeak-ng failed: {exc.stderr.decode(errors='replace').strip()[:120]}") from None
    except subprocess.TimeoutExpired:
        raise SpeechError("espeak-ng took over 30 s") from None
    words = decode(done.stdout, MAX_SPOKEN_SECONDS)
    rng = np.random.default_rng(rendition.noise_seed)
    lead, tail = (np.zeros(int(s * RATE), np.float32) for s in (rendition.lead_seconds, rendition.tail_seconds))
    clip = np.concatenate([lead, words, tail])
    if rendition.snr_db is not None:
        clip = clip + pink_noise(clip.size, rng) * _noise_gain(words, rendition.snr_db)
    return np.clip(clip, -1.0, 1.0).astype(np.float32)


def pink_noise(size: int, rng: np.random.Generator) -> np.ndarray:
    """Unit-RMS 1/f noise (the hum and hiss of a room is closer to pink than to white)."""
    spectrum = np.fft.rfft(rng.standard_normal(size))
    frequency = np.fft.rfftfreq(size)
    spectrum[1:] /= np.sqrt(frequency[1:])
    spectrum[0] = 0.0
    noise = np.fft.irfft(spectrum, size)
    return (noise / (np.sqrt(np.mean(noise**2)) or 1.0)).astype(np.float32)


def _noise_gain(words: np.ndarray, snr_db: float) -> float:
    """The noise RMS that gives ``snr_db`` against the words' RMS (over the voiced part only)."""
    voiced = words[np.abs(words) > 0.01]
    signal = float(np.sqrt(np.mean(voiced**2))) if voiced.size else 0.0
    return signal / (10.0 ** (snr_db / 20.0))
