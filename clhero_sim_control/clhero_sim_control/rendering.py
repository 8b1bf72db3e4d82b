"""Offscreen pictures of the simulation: PNG frames at a sim-time period, an animated GIF of them.

`render_recording` draws a run again from its recording (ground truth and joint_states), after the
run: the pictures then cost the simulation nothing. Shadows are left out where the GL renders in
software (llvmpipe, OSMesa: a shadowed frame costs 0.18 s there, 0.07 s without).

Headless rendering uses EGL (MUJOCO_GL=egl, the package's default without a display; Debian /
Ubuntu package libegl1) or OSMesa (MUJOCO_GL=osmesa, package libosmesa6). Without either the
recorder reports why once and records nothing; the simulation runs on.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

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
#: What the GL_RENDERER string of a software renderer contains.
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "osmesa", "software")


def renders_in_software() -> bool:
    """True when the current GL context renders in software (or cannot say which renderer it is)."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # no PyOpenGL or no context current: assume the slow case
        return True
    text = (name or b"").decode(errors="replace").lower()
    return not text or any(part in text for part in SOFTWARE_RENDERERS)


def offscreen_renderer(model: mujoco.MjModel, size: tuple[int, int]) -> mujoco.Renderer:
    """A renderer of size (width, height), its shadows off where the GL renders in software."""
    width, height = size
    renderer = mujoco.Renderer(model, height=height, width=width)
    if renders_in_software():
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    return renderer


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

    def due(self, sim_time: float) -> bool:
        """True when a frame is due at this sim time."""
        return self.error is None and sim_time + 1e-9 >= self._next_time

    def maybe_record(self, simulation) -> Optional[Path]:
        if not self.due(simulation.time):
            return None
        self._next_time = simulation.time + self.period_s
        try:
            if self._renderer is None:
                self.folder.mkdir(parents=True, exist_ok=True)
                self._renderer = offscreen_renderer(simulation.model, self.size)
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


@dataclass(frozen=True)
class RecordedBodyState:
    """One moment of a recorded run: sim time [s], chassis position and orientation (w, x, y, z),
    the legs' unwrapped angles [rad] and compressions [m]."""

    time: float
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    leg_angles: tuple[float, ...]
    compressions: tuple[float, ...]


def body_states(poses: Sequence[tuple[float, tuple, tuple]],
                joints: Sequence[tuple[float, tuple, tuple]]) -> list[RecordedBodyState]:
    """Pair each joint state (time, angles, compressions) with the newest pose (time, position,
    orientation) not after it; joint states before the first pose are left out."""
    pose_times = [pose[0] for pose in poses]
    states = []
    for time_s, angles, compressions in joints:
        index = bisect_right(pose_times, time_s + 1e-9) - 1
        if index < 0:
            continue
        _, position, orientation = poses[index]
        states.append(RecordedBodyState(time_s, tuple(position), tuple(orientation), tuple(angles),
                                        tuple(compressions)))
    return states


def render_states(simulation, states: Sequence[RecordedBodyState], recorder: FrameRecorder) -> list[Path]:
    """Render recorded states into the recorder's frames (every recorder.period_s of their sim time)."""
    for state in states:
        if not recorder.due(state.time):
            continue
        simulation.show_state(state.position, state.orientation, state.leg_angles, state.compressions)
        simulation.data.time = state.time
        recorder.maybe_record(simulation)
        if recorder.error is not None:
            break
    return recorder.frames
