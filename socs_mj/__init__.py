"""socs_mj: Simultaneous Object Collecting and Shepherding on MuJoCo.

`socs_mj.load(name_or_path, seed=None, **overrides)` returns a dm_control
Environment, as the dm_control suite's `load()` does. The layers, lowest first:
core, config, sim, control, env, io, analysis, cli (each says in its `__init__`
what it does and what it may import).
"""

import os

# Headless by default: without a display GLFW would warn at import. Rendering code
# sets MUJOCO_GL=egl itself before importing MuJoCo's GL bindings.
os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.core.version import __version__  # noqa: E402
from socs_mj.env.task import load  # noqa: E402

__all__ = ["__version__", "load"]
