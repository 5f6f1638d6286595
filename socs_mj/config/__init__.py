"""config: scenario files. The schema (frozen dataclasses), the TOML reader with its
one-line errors, every validation rule, reachability from the depot, --set overrides,
and loading by name or path.

May import: socs_mj.core."""

from socs_mj.config.loader import load_scenario, parse_scenario, resolve_scenario, scenario_names
from socs_mj.config.overrides import apply_overrides, parse_override
from socs_mj.config.reach import (
    ReachMap,
    goal_reachable,
    reach_map,
    reachable_cells,
    reachable_points,
    unreachable_particles,
)
from socs_mj.config.schema import (
    DEPOT_SPACING,
    Arena,
    Cluster,
    Depot,
    Flock,
    Goal,
    Obstacle,
    Particles,
    Robots,
    Scenario,
    ScenarioError,
    Scoring,
    Sensors,
    Sim,
    Supervisor,
)
from socs_mj.config.space import depot_grid, free_points, hits_obstacle, inside_arena

__all__ = [
    "DEPOT_SPACING",
    "Arena",
    "Cluster",
    "Depot",
    "Flock",
    "Goal",
    "Obstacle",
    "Particles",
    "ReachMap",
    "Robots",
    "Scenario",
    "ScenarioError",
    "Scoring",
    "Sensors",
    "Sim",
    "Supervisor",
    "apply_overrides",
    "depot_grid",
    "free_points",
    "goal_reachable",
    "hits_obstacle",
    "inside_arena",
    "load_scenario",
    "parse_override",
    "parse_scenario",
    "reach_map",
    "reachable_cells",
    "reachable_points",
    "resolve_scenario",
    "scenario_names",
    "unreachable_particles",
]
