"""Camera streams of an episode: H.264 MP4 (through imageio-ffmpeg's bundled ffmpeg), and back.

Frame ``i`` is shown at ``i / fps`` seconds (constant frame rate), which is how LeRobot's decoders
find the frame of a timestamp. A keyframe every 2 frames (as LeRobot encodes) keeps random access
cheap for training; one encoder thread keeps the bytes the same on every machine.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lilac.data.stats import ImageStats

ENCODER_OPTIONS = ["-g", "2", "-crf", "23", "-preset", "veryfast", "-threads", "1", "-movflags", "+faststart"]


class VideoError(ValueError):
    """A camera frame or stream is not what the dataset declares."""


@dataclass
class EncodedVideo:
    """One camera's stream of one episode: the MP4 file's bytes, its frame count and pixel stats."""

    data: bytes
    frames: int
    stats: dict


class EpisodeVideo:
    """Encode frames as they come (constant memory); ``finish()`` returns the ``EncodedVideo``."""

    def __init__(self, height: int, width: int, fps: int):
        import imageio_ffmpeg

        if height % 2 or width % 2:
            raise VideoError(f"camera frames must have even sides for H.264 4:2:0, got {height}x{width}")
        self.shape = (height, width, 3)
        fd, self._path = tempfile.mkstemp(prefix="lilac-episode-", suffix=".mp4")
        os.close(fd)
        self._writer = imageio_ffmpeg.write_frames(
            self._path,
            (width, height),
            fps=fps,
            codec="libx264",
            quality=None,
            macro_block_size=1,
            output_params=ENCODER_OPTIONS,
        )
        self._writer.send(None)
        self._stats = ImageStats()
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame)
        if frame.shape != self.shape or frame.dtype != np.uint8:
            raise VideoError(f"camera frame must be {self.shape} uint8, got {frame.shape} {frame.dtype}")
        self._writer.send(np.ascontiguousarray(frame))
        self._stats.add(frame)
        self.frames += 1

    def finish(self) -> EncodedVideo:
        try:
            self._writer.close()
            return EncodedVideo(Path(self._path).read_bytes(), self.frames, self._stats.stats())
        finally:
            Path(self._path).unlink(missing_ok=True)

    def abort(self) -> None:
        try:
            self._writer.close()
        finally:
            Path(self._path).unlink(missing_ok=True)


def encode(frames, fps: int) -> EncodedVideo:
    """Encode an iterable of (H, W, 3) uint8 frames."""
    video = None
    try:
        for frame in frames:
            if video is None:
                video = EpisodeVideo(frame.shape[0], frame.shape[1], fps)
            video.add(frame)
    except BaseException:
        if video is not None:
            video.abort()
        raise
    if video is None:
        raise VideoError("no frames to encode")
    return video.finish()


def read_frames(path: str | Path) -> np.ndarray:
    """Every frame of an MP4 as (frames, H, W, 3) uint8."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    width, height = meta["size"]
    frames = [np.frombuffer(buf, np.uint8).reshape(height, width, 3) for buf in reader]
    return np.stack(frames) if frames else np.zeros((0, height, width, 3), np.uint8)


def count_frames(path: str | Path) -> int:
    import imageio_ffmpeg

    return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])
