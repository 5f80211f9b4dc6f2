"""Choosing MuJoCo's offscreen OpenGL backend on a machine with no display and no GPU.

MuJoCo binds its GL context class when `mujoco` is first imported (from MUJOCO_GL), and
PyOpenGL binds its platform on first import (from PYOPENGL_PLATFORM), so both variables must be
set before either is imported: call `configure_offscreen_gl()` first thing in a process that
renders. EGL on Mesa's llvmpipe (surfaceless, no X server) is preferred; OSMesa is the fallback.
Both come from Debian packages (scripts/install_viz_deps.sh).
"""

from __future__ import annotations

import ctypes.util
import os
import sys

BACKENDS = ("egl", "osmesa")
INSTALL_HINT = "install the Debian packages with scripts/install_viz_deps.sh"


def _library_present(backend: str) -> bool:
    return ctypes.util.find_library({"egl": "EGL", "osmesa": "OSMesa"}[backend]) is not None


def configure_offscreen_gl(backend: str | None = None) -> str:
    """Set MUJOCO_GL / PYOPENGL_PLATFORM for headless rendering and return the backend used.

    An explicit `backend`, else an existing MUJOCO_GL, else the first of egl, osmesa whose
    library is installed. Raises RuntimeError when mujoco was already imported with a different
    backend (the choice can no longer take effect in this process).
    """
    chosen = backend or os.environ.get("MUJOCO_GL", "").lower().strip()
    if not chosen:
        chosen = next((b for b in BACKENDS if _library_present(b)), "")
        if not chosen:
            raise RuntimeError(f"no offscreen OpenGL library (libEGL or libOSMesa); {INSTALL_HINT}")
    if chosen not in BACKENDS:
        raise RuntimeError(f"offscreen rendering needs MUJOCO_GL=egl or osmesa, got {chosen!r}")
    if "mujoco" in sys.modules and os.environ.get("MUJOCO_GL", "").lower() != chosen:
        raise RuntimeError(
            f"mujoco was imported before the GL backend was chosen; run with MUJOCO_GL={chosen} "
            f"PYOPENGL_PLATFORM={chosen} set in the environment")
    os.environ["MUJOCO_GL"] = chosen
    os.environ["PYOPENGL_PLATFORM"] = chosen
    return chosen
