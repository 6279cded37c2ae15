"""Reading the frames of pictures and videos (`iter_frames`), and the optional extra's imports.
Part of `analysis.measure` (its docstring describes the pipeline)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.measure.settings import _int
from seedcal.checks import positive
from seedcal.errors import InputError

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv", ".ogv")
_MISSING = "analysis.measure needs imageio, av and scikit-image: pip install 'seedcal[measure]'"


def _imports():
    try:
        import imageio.v3 as iio
        import skimage  # noqa: F401
    except ImportError as exc:  # a missing extra is an installation problem, not bad input
        raise RuntimeError(f"{_MISSING} ({exc})") from None
    return iio



# reading
@dataclass(frozen=True, eq=False)
class MediaFrame:
    """One picture: `image` (H, W, 3) float64 RGB in [0, 1]; `source` its file; `frame` its index
    in that file; `sequence` its index over all inputs; `time_s` [s] (None without a frame rate)."""

    image: np.ndarray
    source: str
    frame: int
    sequence: int
    time_s: float | None


def _as_rgb(img, where) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype == bool:
        a = a.astype(float)
    elif np.issubdtype(a.dtype, np.integer):
        a = a.astype(float) / float(np.iinfo(a.dtype).max)
    elif np.issubdtype(a.dtype, np.floating):
        a = a.astype(float)
        if not np.all(np.isfinite(a)):
            raise InputError(f"{where}: the picture holds non-finite values")
        top = float(a.max()) if a.size else 0.0
        if top > 1.0:
            a = a / top
    else:
        raise InputError(f"{where}: pixel type {a.dtype} is not an image")
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    elif a.ndim == 3 and a.shape[2] in (1, 2):  # grey (+ alpha)
        a = np.repeat(a[:, :, :1], 3, axis=2)
    elif a.ndim == 3 and a.shape[2] in (3, 4):  # RGB (+ alpha, dropped: the camera has none)
        a = a[:, :, :3]
    else:
        raise InputError(f"{where}: shape {a.shape} is not a picture (need H x W, H x W x 3 or 4)")
    if a.shape[0] < 16 or a.shape[1] < 16:
        raise InputError(f"{where}: {a.shape[1]} x {a.shape[0]} px is too small for a drum")
    return np.ascontiguousarray(np.clip(a, 0.0, 1.0))


def _is_video(path: Path) -> bool:
    return path.suffix.lower() in VIDEO_EXTENSIONS


def _file_frames(path: Path):
    """(frame index, array) of one file, and the container's frame rate (None for pictures)."""
    iio = _imports()
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not an image or video")
    video = _is_video(path)
    # a file named like neither is tried as a picture, then as a video
    tries = [True] if video else ([False] if path.suffix.lower() in IMAGE_EXTENSIONS else [False, True])
    for attempt, as_video in enumerate(tries):
        fps = None
        try:
            if as_video:
                meta = iio.immeta(path, plugin="pyav")
                fps = meta.get("fps")
                it = iio.imiter(path, plugin="pyav")
            else:
                import warnings
                with warnings.catch_warnings():  # imageio's search of its legacy plugins warns
                    warnings.simplefilter("ignore", DeprecationWarning)
                    it = iio.imiter(path)
                    first = next(it, None)
                break
            first = next(it, None)
            break
        except Exception as exc:  # every reader has its own errors: name the file, say why
            if attempt + 1 < len(tries):
                continue
            kind = "a video" if video else ("an image" if len(tries) == 1 else "an image or a video")
            why = str(exc).splitlines()[0] if str(exc) else ""
            raise InputError(f"{path}: cannot read as {kind} ({type(exc).__name__}: {why})") from None
    if first is None:
        raise InputError(f"{path}: holds no frames")

    def gen():
        yield 0, first
        k = 1
        while True:
            try:
                img = next(it)
            except StopIteration:
                return
            except Exception as exc:
                raise InputError(f"{path}, frame {k}: cannot decode ({type(exc).__name__})") from None
            yield k, img
            k += 1

    return gen(), (float(fps) if fps else None)


def iter_frames(paths, *, every=1, fps=None):
    """Yield `MediaFrame`s of image files and videos, every `every`-th frame over all inputs.

    Parameters
    ----------
    paths : path or list of paths
        Pictures (PNG, JPEG, TIFF, BMP; a multi-page TIFF counts as frames) and videos, in time
        order.
    every : int
        Keep frames 0, every, 2 every, ... of the whole sequence.
    fps : float, optional
        Recording frame rate [1/s]; frame n of the sequence is at n / fps. Default: the first
        video's container rate; pictures alone have no time (`time_s` None).
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("paths: no image or video files given")
    every = _int(every, "every", 1)
    if fps is not None:
        fps = positive(fps, "fps")
    seq = 0
    for path in paths:
        frames, container_fps = _file_frames(path)
        if fps is None and container_fps is not None:
            fps = container_fps
        for k, img in frames:
            if seq % every == 0:
                yield MediaFrame(image=_as_rgb(img, f"{path}, frame {k}"), source=str(path), frame=k,
                                 sequence=seq, time_s=None if fps is None else seq / fps)
            seq += 1
