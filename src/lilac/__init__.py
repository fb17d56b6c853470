"""lilac: language-guided shared autonomy for robot manipulation (LILAC, HRI 2023), in simulation."""

import os

# MuJoCo picks its OpenGL backend when it is first imported: default to headless EGL, but never
# override a backend the user chose.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
