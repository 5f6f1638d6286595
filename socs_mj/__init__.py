"""socs_mj: Simultaneous Object Collecting and Shepherding on MuJoCo.

`socs_mj.load(name_or_path, seed=None, control="auto", **overrides)` returns a dm_control
Environment, as the dm_control suite's `load()` does. The layers, lowest first:
core, config, sim, control, env, io, analysis, cli (each says in its `__init__`
what it does and what it may import).
"""

import os

# Headless by default: without a display GLFW would warn at import. Rendering code
# sets MUJOCO_GL=egl itself before importing MuJoCo's GL bindings.
os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.core.version import __version__  # noqa: E402


def load(task_name_or_path="paper_fig8", seed=None, control="auto", **overrides):
    """A dm_control Environment for a bundled scenario name or a TOML path; `control` is
    the action mode, "auto", "supervisor" or "velocity".

    The import is deferred so that `import socs_mj` (and `socs --help`) does not pay
    for MuJoCo and dm_control; see socs_mj.env.suite.load.
    """
    from socs_mj.env.suite import load as load_task

    return load_task(task_name_or_path, seed, control=control, **overrides)


__all__ = ["__version__", "load"]
