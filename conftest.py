"""For the whole test suite: headless rendering (EGL) unless the environment says otherwise;
it must be set before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
