"""socs_mj: Simultaneous Object Collecting and Shepherding on MuJoCo.

`socs_mj.load(name_or_path, seed=None, **overrides)` returns a dm_control
Environment, as the dm_control suite's `load()` does.
"""

import os

# Headless by default: without a display GLFW would warn at import. Rendering code
# sets MUJOCO_GL=egl itself before importing MuJoCo's GL bindings.
os.environ.setdefault("MUJOCO_GL", "disable")

__version__ = "0.1.0"


def load(task_name_or_path="paper_fig8", seed=None, **overrides):
    """A dm_control Environment for a bundled scenario name or a TOML path."""
    from socs_mj.task import load as _load

    return _load(task_name_or_path, seed, **overrides)
