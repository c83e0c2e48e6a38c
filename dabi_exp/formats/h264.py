"""Browser-playable mp4: H.264 (libx264), yuv420p, moov atom first, written with PyAV.

OpenCV's ``mp4v`` fourcc writes MPEG-4 Part 2, which browsers and TensorBoard do not play; H.264
in yuv420p is what every browser decodes. yuv420p needs even sizes, so an odd width or height is
padded by one edge row/column. The file is written beside its destination and renamed into place
when closed, so a reader never sees half a video.
"""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path

import numpy as np

from dabi_exp.util.atomic_io import publish_mode

CODEC = "libx264"
PIX_FMT = "yuv420p"


def frame_rate(fps: float) -> Fraction:
    """``fps`` as the exact fraction the container stores (29.97 -> 30000/1001)."""
    if not fps > 0:
        raise ValueError(f"video fps must be positive, got {fps}")
    return Fraction(fps).limit_denominator(1001)


class H264Writer:
    """``write(rgb)`` frames of one size (uint8 [H, W, 3]), then ``close()`` -> the mp4's path."""

    def __init__(self, path: str | Path, fps: float, crf: int = 23, preset: str = "veryfast",
                 gop: int | None = None):
        self.path = Path(path)
        self.rate = frame_rate(fps)
        self.crf, self.preset, self.gop = int(crf), str(preset), gop
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp{self.path.suffix or '.mp4'}")
        self._container = None
        self._stream = None
        self._shape: tuple[int, int] | None = None
        self.frames = 0

    def _open(self, h: int, w: int) -> None:
        import av

        self.path.parent.mkdir(parents=True, exist_ok=True)
        # +faststart puts the index before the data so a browser starts playing before the end.
        self._container = av.open(str(self.tmp), mode="w", format="mp4",
                                  options={"movflags": "+faststart"})
        stream = self._container.add_stream(CODEC, rate=self.rate)
        stream.width, stream.height = w + (w % 2), h + (h % 2)
        stream.pix_fmt = PIX_FMT
        options = {"crf": str(self.crf), "preset": self.preset}
        if self.gop:
            options["g"] = str(int(self.gop))
        stream.options = options
        stream.codec_context.time_base = 1 / self.rate
        self._stream = stream
        self._shape = (h, w)

    def write(self, rgb: np.ndarray) -> None:
        import av

        rgb = np.asarray(rgb)
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"{self.path}: frames must be uint8 [H, W, 3], got {rgb.dtype} {list(rgb.shape)}")
        if self._container is None:
            self._open(rgb.shape[0], rgb.shape[1])
        elif rgb.shape[:2] != self._shape:
            raise ValueError(f"{self.path}: frame {self.frames} is {rgb.shape[1]}x{rgb.shape[0]}, the first "
                             f"was {self._shape[1]}x{self._shape[0]}")
        h, w = self._shape
        if (h % 2) or (w % 2):
            rgb = np.pad(rgb, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        frame.pts = self.frames
        frame.time_base = 1 / self.rate
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> Path | None:
        """Flush and publish the mp4; ``None`` when no frame was written."""
        if self._container is None:
            return None
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
            with open(self.tmp, "rb") as fh:
                os.fsync(fh.fileno())
            publish_mode(self.tmp)
            os.replace(self.tmp, self.path)
        except BaseException:
            self.abort()
            raise
        self._container = None
        return self.path

    def abort(self) -> None:
        if self._container is not None:
            try:
                self._container.close()
            except Exception:  # noqa: BLE001 - discarding a broken partial file anyway
                pass
            self._container = None
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> H264Writer:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_video(path: str | Path, frames, fps: float, crf: int = 23, **kw) -> Path:
    """Encode ``frames`` (uint8 [F, H, W, 3] or an iterable of [H, W, 3]) as H.264 mp4 at ``path``."""
    with H264Writer(path, fps, crf=crf, **kw) as writer:
        for rgb in frames:
            writer.write(rgb)
    if writer.frames == 0:
        raise ValueError(f"{path}: no frames to write")
    return Path(path)


def read_video(path: str | Path) -> tuple[np.ndarray, list[float], dict]:
    """Decode an mp4 with PyAV -> (uint8 [F, H, W, 3] RGB, frame times in s, stream info)."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        info = {"codec": stream.codec_context.name, "pix_fmt": stream.codec_context.pix_fmt,
                "width": stream.codec_context.width, "height": stream.codec_context.height,
                "fps": float(stream.average_rate) if stream.average_rate else None}
        frames, times = [], []
        for frame in container.decode(stream):
            frames.append(frame.to_ndarray(format="rgb24"))
            times.append(float(frame.time) if frame.time is not None else float("nan"))
    return (np.stack(frames) if frames else np.zeros((0, 0, 0, 3), np.uint8)), times, info
