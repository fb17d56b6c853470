"""Audio in: any container FFmpeg reads (the page's WebM/Opus, WAV, Ogg, MP3...) as 16 kHz mono.

Decoding is bounded: it stops as soon as the clip is longer than the limit, so a long or endless
stream costs no more than the limit's worth of work and memory. Every problem is a
``SpeechError`` with a one-line reason a person can act on ("too long", "does not decode").
"""

from __future__ import annotations

import io
import wave
from pathlib import Path

import numpy as np

RATE = 16_000  # Whisper's sample rate
WINDOW_SECONDS = 0.03  # loudness is judged over windows this long


class SpeechError(ValueError):
    """Audio that cannot be heard: too long, not decodable, not audio at all."""


def decode(source: bytes | str | Path, max_seconds: float) -> np.ndarray:
    """The clip as float32 samples in [-1, 1] at ``RATE``; a ``SpeechError`` if it is over
    ``max_seconds``, has no audio stream, or does not decode."""
    import av

    if isinstance(source, bytes | bytearray) and not source:
        raise SpeechError("the clip is empty")
    if not isinstance(source, bytes | bytearray) and not Path(source).is_file():
        raise SpeechError(f"{source}: no such file")
    limit = int(max_seconds * RATE)
    chunks, total = [], 0
    try:
        with av.open(io.BytesIO(source) if isinstance(source, bytes | bytearray) else str(source)) as container:
            stream = next((s for s in container.streams if s.type == "audio"), None)
            if stream is None:
                raise SpeechError("there is no audio in it")
            resampler = av.AudioResampler(format="s16", layout="mono", rate=RATE)
            for frame in container.decode(stream):
                for out in resampler.resample(frame):
                    chunks.append(out.to_ndarray().reshape(-1))
                    total += chunks[-1].size
                if total > limit:
                    raise SpeechError(f"too long: over {max_seconds:g} s (say one thing at a time)")
            chunks += [out.to_ndarray().reshape(-1) for out in resampler.resample(None)]
    except av.error.FFmpegError as exc:
        raise SpeechError(f"the audio does not decode ({type(exc).__name__})") from None
    samples = np.concatenate(chunks).astype(np.float32) / 32768.0 if chunks else np.zeros(0, np.float32)
    if samples.size > limit:
        raise SpeechError(f"too long: {samples.size / RATE:.1f} s, at most {max_seconds:g} s")
    return samples


def peak_dbfs(samples: np.ndarray) -> float:
    """Loudness of the loudest ``WINDOW_SECONDS`` window (dB relative to full scale; -inf when silent)."""
    size = int(WINDOW_SECONDS * RATE)
    if samples.size == 0:
        return -np.inf
    usable = samples[: samples.size - samples.size % size] if samples.size >= size else samples
    windows = usable.reshape(-1, min(size, usable.size))
    rms = float(np.sqrt(np.mean(windows.astype(np.float64) ** 2, axis=1)).max())
    return 20.0 * np.log10(rms) if rms > 0 else -np.inf


def wav_bytes(samples: np.ndarray, rate: int = RATE) -> bytes:
    """16-bit mono WAV of float samples in [-1, 1]."""
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes((np.clip(samples, -1.0, 1.0) * 32767).astype("<i2").tobytes())
    return buffer.getvalue()
