"""legged_lab: learned legged-robot control on MuJoCo Warp and rsl-rl."""

import os

# MuJoCo chooses its OpenGL backend at import; headless EGL unless the user chose one.
os.environ.setdefault("MUJOCO_GL", "egl")
