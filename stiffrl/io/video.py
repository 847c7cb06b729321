"""Episode videos: frames in, an MP4 (imageio-ffmpeg) or a GIF (pillow) out, written atomically.

imageio is an optional dependency (``pip install "stiffrl[video]"``); without it :func:`open_video`
raises :class:`VideoError` with the one line to show.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl.atomic import atomic_target

#: The containers :func:`open_video` writes, by file suffix.
VIDEO_SUFFIXES = (".mp4", ".gif")


class VideoError(ValueError):
    """A video that cannot be written; ``str()`` is the one line shown to the user."""


def check_video_path(path: Path) -> None:
    """Raise :class:`VideoError` for a suffix that is neither .mp4 nor .gif, or a missing imageio."""
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise VideoError(f"{path}: a video must end in .mp4 or .gif")
    try:
        import imageio  # noqa: F401

        if path.suffix.lower() == ".mp4":
            import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise VideoError(f"{path}: writing videos needs imageio: pip install 'stiffrl[video]'") from None


class _Writer:
    def __init__(self, writer: Any) -> None:
        self._writer = writer
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        """Add one H×W×3 uint8 frame."""
        self._writer.append_data(np.asarray(frame, dtype=np.uint8))
        self.frames += 1


@contextmanager
def open_video(path: str | Path, fps: float) -> Iterator[_Writer]:
    """A writer of frames to ``path`` (.mp4 or .gif) at ``fps``; the file appears only when complete.

    Raises:
        VideoError: an unsupported suffix or a missing optional dependency.
    """
    path = Path(path)
    check_video_path(path)
    import imageio

    suffix = path.suffix.lower()
    with atomic_target(path, suffix=suffix) as tmp:
        if suffix == ".mp4":
            # yuv420p: playable everywhere; sizes not a multiple of 8 are padded (libx264 needs even sides)
            writer = imageio.get_writer(
                tmp,
                format="FFMPEG",
                fps=fps,
                codec="libx264",
                quality=7,
                pixelformat="yuv420p",
                macro_block_size=8,
            )
        else:
            writer = imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
        w = _Writer(writer)
        try:
            yield w
        finally:
            writer.close()
