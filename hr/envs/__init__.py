"""Environments: the combination lock (pure JAX) and OGBench's, plus OGBench data generation.

Importing ``hr`` (which imports this package) prepares the third-party simulators for a
machine without a display, before any of them is imported, so that their import-time noise
never reaches a notebook's output:

- MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` at import; without one it tries GLFW,
  which warns ``X11: The DISPLAY environment variable is missing`` on a headless machine. When
  ``MUJOCO_GL`` is unset and there is no display, it is set to ``egl`` (or ``osmesa``, or
  ``disable`` when neither library exists). Nothing here renders; a user's own setting wins.
- gymnasium warns (with ANSI colour codes) that OGBench's float64 observation bounds are cast
  to float32 ("precision lowered"), once per environment and process: harmless, silenced.
"""

from __future__ import annotations

import os
import sys
import warnings


def headless_gl_backend() -> str | None:
    """The ``MUJOCO_GL`` to use on this machine: None when the user set one or a display exists."""
    if os.environ.get("MUJOCO_GL") or not sys.platform.startswith("linux") or os.environ.get("DISPLAY") \
            or os.environ.get("WAYLAND_DISPLAY"):
        return None
    import ctypes.util  # only on a headless Linux machine

    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            return backend
    return "disable"


def configure_simulators() -> None:
    """Set the MuJoCo GL backend and the warning filters described in the module docstring."""
    backend = headless_gl_backend()
    if backend is not None:
        os.environ["MUJOCO_GL"] = backend
    warnings.filterwarnings("ignore", message=r".*precision lowered by casting to float32",
                            category=UserWarning, module=r"gymnasium\.spaces\.box")


configure_simulators()
