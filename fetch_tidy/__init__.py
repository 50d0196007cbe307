"""fetch-tidy: a Fetch robot that tidies a table of YCB objects, in MuJoCo.

Importing the package registers ``FetchTidy-v0`` with Gymnasium and selects
headless EGL rendering unless ``MUJOCO_GL`` is already set.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from fetch_tidy.errors import ConfigError, FetchTidyError  # noqa: E402

#: The GL back-ends MuJoCo renders through (``MUJOCO_GL``); anything else stops ``import mujoco``.
GL_BACKENDS = ("egl", "osmesa", "glfw")
if os.environ["MUJOCO_GL"].lower() not in GL_BACKENDS:
    raise ConfigError(
        f"MUJOCO_GL={os.environ['MUJOCO_GL']!r}; allowed: {', '.join(GL_BACKENDS)} (unset it to render headless "
        "through EGL)"
    )

from fetch_tidy.registration import register_envs  # noqa: E402

__version__ = "0.1.0"
__all__ = ["FetchTidyError", "__version__", "register_envs"]

register_envs()
