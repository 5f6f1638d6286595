"""Suite-style `load()`: a dm_control Environment of a scenario in one of the action
modes, `auto` (socs_mj.env.task) or `supervisor` and `velocity` (socs_mj.env.modes)."""

from __future__ import annotations

from collections.abc import Mapping

from dm_control.rl import control as control_lib

from socs_mj.config import Scenario, load_scenario
from socs_mj.env import modes, task
from socs_mj.sim.physics import SocsPhysics

CONTROL_MODES = ("auto", "supervisor", "velocity")


def load(
    task_name_or_path: str = "paper_fig8",
    seed: int | None = None,
    overrides: Mapping[str, object] | None = None,
    control: str = "auto",
    **kwargs,
) -> control_lib.Environment:
    """A dm_control Environment for a bundled name or a TOML path.

    Scenario keys are overridden with `overrides={"flock.split": False}` or as keyword
    arguments with `__` for the dots (`supervisor__alpha=0.3`). `control` is the
    action mode, one of CONTROL_MODES.
    """
    merged = dict(overrides or {})
    merged.update({key.replace("__", "."): value for key, value in kwargs.items()})
    scenario = load_scenario(task_name_or_path, merged or None)
    return environment(scenario, seed, control=control)


def environment(
    scenario: Scenario,
    seed: int | None = None,
    explorer_factory=None,
    control: str = "auto",
    physics: SocsPhysics | None = None,
) -> control_lib.Environment:
    """The Environment of an already loaded scenario in `control` mode; the other
    arguments as in socs_mj.env.task.environment."""
    if control not in CONTROL_MODES:
        raise ValueError(f"unknown control mode {control!r}; use {', '.join(CONTROL_MODES)}")
    if control == "auto":
        return task.environment(scenario, seed, explorer_factory, physics)
    physics = physics or SocsPhysics.from_scenario(scenario)
    return modes.mode_environment(control, physics, scenario, seed, explorer_factory)
