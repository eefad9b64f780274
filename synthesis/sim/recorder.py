"""Recording attempts: frames from pybullet's TinyRenderer, written by Pillow."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from graspkb.kb import constants as C

__all__ = ["Recorder"]

CAMERA_DISTANCE = 0.55  # m from the target
CAMERA_YAW, CAMERA_PITCH = 40.0, -25.0  # degrees
CAMERA_FOV = 50.0  # degrees, vertical
CAMERA_NEAR, CAMERA_FAR = 0.02, 3.0  # m, clipping planes


class Recorder:
    """Frames from pybullet's TinyRenderer, written by Pillow.

    Where they go depends on ``path``: ``OUT.gif`` an animated GIF; a path without a
    suffix, or an existing folder, a folder of ``frame_0000.png``, ... (created when
    needed); any other suffix PNG frames beside it (``OUT.png``: ``OUT_0000.png``, ...).
    :meth:`summary` says what :meth:`write` wrote.

    Parameters
    ----------
    path : str, Path or None
        None records nothing.
    every : int
        One frame every this many physics steps.
    size : (int, int)
        Width and height of a frame, pixels.
    """

    def __init__(self, path: str | Path | None, every: int = 12,
                 size: tuple[int, int] = (320, 240)):
        self.path = None if path is None else Path(path)
        self.every, self.size = every, size
        self.frames: list[Any] = []
        self.target = np.zeros(3)  # world point (m) the camera looks at
        self.written: list[Path] = []

    @property
    def folder(self) -> bool:
        """Whether the frames go into the folder ``path``."""
        return self.path is not None and (self.path.is_dir() or not self.path.suffix)

    def capture(self, bullet: Any, step: int) -> None:
        """Render a frame of a client (BulletClient) at physics step ``step``, if due.

        Parameters
        ----------
        bullet : BulletClient
            The physics client.
        step : int
            The physics step (``SIM_TIME_STEP`` s each); a frame every ``every`` steps.
        """
        if self.path is None or step % self.every:
            return
        from PIL import Image

        w, h = self.size
        view = bullet.computeViewMatrixFromYawPitchRoll(
            self.target.tolist(), CAMERA_DISTANCE, CAMERA_YAW, CAMERA_PITCH, 0.0, 2)
        proj = bullet.computeProjectionMatrixFOV(CAMERA_FOV, w / h, CAMERA_NEAR, CAMERA_FAR)
        img = bullet.getCameraImage(w, h, view, proj, renderer=bullet.ER_TINY_RENDERER)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))
        self.frames.append(Image.fromarray(rgba[:, :, :3]))

    def _frame_paths(self) -> list[Path]:
        assert self.path is not None
        if self.folder:
            return [self.path / f"frame_{i:04d}.png" for i in range(len(self.frames))]
        return [self.path.with_name(f"{self.path.stem}_{i:04d}.png")
                for i in range(len(self.frames))]

    def write(self) -> Path | None:
        """Write the frames; returns ``path`` (None when nothing was recorded)."""
        if self.path is None or not self.frames:
            return None
        if self.folder:
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        from graspkb.kb.files import atomic_write

        if self.path.suffix.lower() == ".gif" and not self.path.is_dir():
            with atomic_write(self.path, "wb") as fh:  # the old GIF stays if this fails
                self.frames[0].save(fh, format="GIF", save_all=True,
                                    append_images=self.frames[1:],
                                    duration=int(1000 * self.every * C.SIM_TIME_STEP), loop=0)
            self.written = [self.path]
        else:
            paths = self._frame_paths()
            for frame, out in zip(self.frames, paths, strict=True):
                with atomic_write(out, "wb") as fh:  # each frame whole or not at all
                    frame.save(fh, format="PNG")
            self.written = paths
        return self.path

    def summary(self) -> str:
        """What :meth:`write` wrote, for the command line's ``wrote ...`` line."""
        n = len(self.frames)
        if not self.written:
            return "no frames (nothing was recorded)"
        if self.written == [self.path]:
            return f"{self.path} ({n} frames)"
        first, last = self.written[0], self.written[-1]
        if self.folder:
            return f"{n} frames to {self.path}{os.sep} ({first.name} ... {last.name})"
        return f"{n} frames beside {self.path}: {first.name} ... {last.name}"
