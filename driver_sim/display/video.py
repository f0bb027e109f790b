# SPDX-License-Identifier: Apache-2.0
"""Frames to files: an H.264 MP4 or numbered PNGs, through PyAV (its wheel ships FFmpeg's
libav with libx264 and the PNG codec: nothing else to install), and reading them back.

Both writers are context managers (opened by ``__enter__``). The MP4 is written to a
hidden temporary name beside its target and renamed when it is complete, so an interrupted
replay leaves no truncated video under the requested name. PyAV is imported only here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.errors import ConfigError

__all__ = ['FRAME_PATTERN', 'PngFrameWriter', 'VideoInfo', 'VideoWriter', 'probe_video',
           'read_png']

#: File names of `PngFrameWriter` (frame k, from 0).
FRAME_PATTERN = 'frame_{:06d}.png'

Image = npt.NDArray[np.uint8]


def _rate(fps_hz: float) -> Fraction:
    """The frame rate as the container wants it (29.97 -> 30000/1001)."""
    return Fraction(fps_hz).limit_denominator(1001)


class VideoWriter:
    """An H.264 MP4 (yuv420p, the pixel format every player reads).

    Parameters
    ----------
    path : str or Path
        The .mp4 to write (replaced when complete).
    width_px, height_px : int
        Frame size [px]; both even (yuv420p halves the colour planes).
    fps_hz : float
        Frame rate [Hz].
    crf : int, optional
        x264 constant rate factor (18: visually lossless; 0 lossless, 51 worst).

    Raises
    ------
    ConfigError
        If the size is odd.
    """

    def __init__(self, path: str | Path, *, width_px: int, height_px: int, fps_hz: float,
                 crf: int = 18) -> None:
        if width_px % 2 or height_px % 2:
            raise ConfigError(f'an MP4 (H.264, yuv420p) needs an even width and height, got '
                              f'{width_px}x{height_px}; give an even --width/--height, or '
                              'write PNGs with --frames')
        self.path = Path(path)
        self.width_px, self.height_px, self.fps_hz, self.crf = width_px, height_px, fps_hz, crf
        self.frames = 0
        self._tmp = self.path.with_name(f'.{self.path.name}.part')
        self._container: Any = None
        self._stream: Any = None

    def __enter__(self) -> VideoWriter:
        import av
        self._container = av.open(str(self._tmp), 'w', format='mp4')
        s = self._container.add_stream('libx264', rate=_rate(self.fps_hz))
        s.width, s.height, s.pix_fmt = self.width_px, self.height_px, 'yuv420p'
        s.options = {'crf': str(self.crf), 'preset': 'veryfast'}
        self._stream = s
        return self

    def write(self, image: Image) -> None:
        """Append one (height, width, 3) RGB frame."""
        import av
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format='rgb24')
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if kind is None:
                for packet in self._stream.encode(None):     # flush the encoder
                    self._container.mux(packet)
        finally:
            self._container.close()
            if kind is None:
                os.replace(self._tmp, self.path)
            else:
                self._tmp.unlink(missing_ok=True)


class PngFrameWriter:
    """Numbered PNGs (`FRAME_PATTERN`) in a directory, made if missing.

    Parameters
    ----------
    directory : str or Path
        Where the frames go.
    compression_level : int, optional
        zlib level 0-9 (the same pixels at every level; 1 is fast).
    """

    def __init__(self, directory: str | Path, *, compression_level: int = 1) -> None:
        self.directory = Path(directory)
        self.compression_level = compression_level
        self.frames = 0
        self._codec: Any = None

    def __enter__(self) -> PngFrameWriter:
        self.directory.mkdir(parents=True, exist_ok=True)
        return self

    def write(self, image: Image) -> None:
        """Write the next frame."""
        import av
        h, w = image.shape[:2]
        if self._codec is None or (self._codec.width, self._codec.height) != (w, h):
            self._codec = av.CodecContext.create('png', 'w')
            self._codec.width, self._codec.height, self._codec.pix_fmt = w, h, 'rgb24'
            self._codec.options = {'compression_level': str(self.compression_level)}
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format='rgb24')
        data = b''.join(bytes(p) for p in self._codec.encode(frame))
        (self.directory / FRAME_PATTERN.format(self.frames)).write_bytes(data)
        self.frames += 1

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._codec = None


def read_png(path: str | Path) -> Image:
    """A PNG as a (height, width, 3) RGB array."""
    import av
    with av.open(str(path)) as container:
        frame = next(container.decode(video=0))
        return np.asarray(frame.to_ndarray(format='rgb24'))


@dataclass(frozen=True, slots=True)
class VideoInfo:
    """A video as decoded back.

    Attributes
    ----------
    frames : int
        Frames decoded.
    width_px, height_px : int
        Frame size [px].
    fps_hz : float
        The stream's frame rate [Hz].
    codec : str
        Codec name (``h264``).
    """

    frames: int
    width_px: int
    height_px: int
    fps_hz: float
    codec: str


def probe_video(path: str | Path, *, keep: tuple[int, ...] = ()) -> tuple[VideoInfo,
                                                                           dict[int, Image]]:
    """Decode every frame of a video.

    Parameters
    ----------
    path : str or Path
        The video.
    keep : tuple of int, optional
        Indices of frames to return as RGB arrays.

    Returns
    -------
    info : VideoInfo
    frames : dict
        index -> (height, width, 3) uint8, for the indices in `keep`.
    """
    import av
    kept: dict[int, Image] = {}
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        n = 0
        for frame in container.decode(stream):
            if n in keep:
                kept[n] = np.asarray(frame.to_ndarray(format='rgb24'))
            n += 1
        info = VideoInfo(n, stream.codec_context.width, stream.codec_context.height,
                         float(stream.average_rate or stream.base_rate or 0.0),
                         stream.codec_context.name)
    return info, kept
