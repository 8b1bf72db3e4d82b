"""Simulated actuator interfaces of the CLHeRo: MuJoCo physics and ideal kinematic legs."""

import os

# MuJoCo picks its OpenGL backend when it is first imported. Without a display, offscreen
# rendering needs EGL (or OSMesa, set MUJOCO_GL=osmesa); a user's own choice wins.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
