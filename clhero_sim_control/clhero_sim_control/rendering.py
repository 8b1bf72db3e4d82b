"""Offscreen pictures of the simulation: PNG frames at a sim-time period, an animated GIF of them.

Headless rendering uses EGL (MUJOCO_GL=egl, the package's default without a display; Debian /
Ubuntu package libegl1) or OSMesa (MUJOCO_GL=osmesa, package libosmesa6). Without either the
recorder reports why once and records nothing; the simulation runs on.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import mujoco

from clhero_core.atomic_files import replacing

#: Tracking camera: distance [m], elevation and azimuth [deg] (front-left view).
CAMERA_DISTANCE_M = 1.4
CAMERA_ELEVATION_DEG = -22.0
CAMERA_AZIMUTH_DEG = 140.0


@dataclass(frozen=True)
class CameraView:
    """Where the tracking camera looks from: distance [m], elevation and azimuth [deg] (MuJoCo's
    free-camera convention: azimuth 90 looks along +y, at the robot's right side)."""

    distance_m: float = CAMERA_DISTANCE_M
    elevation_deg: float = CAMERA_ELEVATION_DEG
    azimuth_deg: float = CAMERA_AZIMUTH_DEG
#: Frame duration of the GIF [ms].
GIF_FRAME_MS = 100


def tracking_camera(model: mujoco.MjModel, view: CameraView = CameraView()) -> mujoco.MjvCamera:
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body("base_link").id
    camera.distance, camera.elevation, camera.azimuth = view.distance_m, view.elevation_deg, view.azimuth_deg
    return camera


def save_png(pixels, path: Path) -> None:
    """Write an RGB array atomically (Pillow)."""
    from PIL import Image

    with replacing(path) as temporary:
        Image.fromarray(pixels).save(temporary, format="PNG")


class FrameRecorder:
    """Renders the simulation every period_s of sim time into folder/frame_NNNNN.png.

    Must be used from one thread (the OpenGL context belongs to the thread that made it).
    """

    def __init__(self, folder: Path, period_s: float, size: tuple[int, int], view: CameraView = CameraView()) -> None:
        self.folder, self.period_s, self.size, self.view = folder, period_s, size, view
        self.frames: list[Path] = []
        self.error: Optional[str] = None
        self._renderer: Optional[mujoco.Renderer] = None
        self._camera: Optional[mujoco.MjvCamera] = None
        self._next_time = 0.0

    def maybe_record(self, simulation) -> Optional[Path]:
        if self.error is not None or simulation.time + 1e-9 < self._next_time:
            return None
        self._next_time = simulation.time + self.period_s
        try:
            if self._renderer is None:
                self.folder.mkdir(parents=True, exist_ok=True)
                width, height = self.size
                self._renderer = mujoco.Renderer(simulation.model, height=height, width=width)
                self._camera = tracking_camera(simulation.model, self.view)
            self._renderer.update_scene(simulation.data, camera=self._camera)
            path = self.folder / f"frame_{len(self.frames):05d}.png"
            save_png(self._renderer.render(), path)
        except Exception as error:  # no GL backend, no disk space: say so once, keep simulating
            self.error = f"{type(error).__name__}: {error}"
            return None
        self.frames.append(path)
        return path

    def write_gif(self, path: Path) -> Optional[Path]:
        """Assemble the frames into an animated GIF (atomically); None when there are none."""
        if not self.frames:
            return None
        from PIL import Image

        images = [Image.open(frame).convert("P", palette=Image.Palette.ADAPTIVE) for frame in self.frames]
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path) as temporary:
            images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:],
                           duration=GIF_FRAME_MS, loop=0)
        return path

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
