"""Scenes of any size the loader accepts compile and step (issue 13): MuJoCo's memory is
sized from the scene (socs_mj.config.limits.arena_bytes), a reset makes no contacts
between the bodies it piles up at the origin, a scene too large for the machine is
refused in one line, and the scene's text, built fast, is what dm_control would write."""

from __future__ import annotations

import pytest

from socs_mj.config import ScenarioError, limits, load_scenario, parse_scenario
from socs_mj.env.task import environment
from socs_mj.sim.scene import build_model, scene_xml


def crowd(particles: int, robots: int = 3) -> str:
    """A 12 m arena with `particles` moving particles in one wide cluster."""
    return f"""
name = "crowd"
[arena]
size = [12.0, 12.0]
[robots]
count = {robots}
[depot]
center = [10.5, 1.0]
size = [2.0, 1.0]
[goal]
center = [6.0, 10.5]
radius = 1.0
[[particles.clusters]]
center = [5.0, 5.0]
count = {particles}
spread = 2.0
[supervisor]
t_min = 0.5
t_max = 1.0
"""


def test_the_arena_grows_with_the_square_of_the_bodies():
    small, large = (parse_scenario(crowd(m), "crowd.toml") for m in (100, 1000))
    assert limits.arena_bytes(small) >= limits.ARENA_BASE_BYTES
    growth = limits.arena_bytes(large) - limits.ARENA_BASE_BYTES
    bodies = 1 + 3 + 1000
    assert growth >= limits.PAIR_BUFFERS * 4 * bodies * (bodies - 1) // 2


def test_a_scene_sized_by_the_estimate_alone_steps_to_its_end(monkeypatch):
    """With no fixed base at all, the estimate still holds MuJoCo's broadphase and
    contacts: the episode runs out without a stack overflow or a full contact arena."""
    monkeypatch.setattr(limits, "ARENA_BASE_BYTES", 0)
    env = environment(parse_scenario(crowd(150), "crowd.toml"), 0)
    assert env.physics.data.narena < 16 * 2**20  # under the fixed arena it replaces
    step = env.reset()
    while not step.last():
        step = env.step()
    assert env.physics.time() > 1.9 and env.physics.warnings() == {}


def test_a_reset_piles_the_bodies_at_the_origin_without_contacts():
    env = environment(parse_scenario(crowd(50), "crowd.toml"), 0)
    env.physics.reset()
    assert env.physics.data.ncon == 0 and env.physics.warnings() == {}
    env.reset()  # the task spreads them out: robots in the depot, particles in the cluster
    assert env.physics.particle_qpos.min() > 0.5


def test_a_scene_too_large_for_the_machine_is_refused_in_one_line(monkeypatch):
    monkeypatch.setattr(limits, "machine_bytes", lambda: 32 * 2**20)
    with pytest.raises(ScenarioError) as refused:
        parse_scenario(crowd(2000), "crowd.toml")
    message = str(refused.value)
    assert "\n" not in message
    assert "2000 particles and 3 robots need" in message and "32 MiB available" in message
    assert "[particles] clusters" in message


@pytest.mark.parametrize("name", ["paper_fig8", "fishnet_3d"])
def test_the_fast_scene_text_is_dm_controls_own(name):
    centre = [6.0, 8.0, 5.0] if name == "fishnet_3d" else [3.0, 3.0]
    few = [{"center": centre, "count": 3, "spread": 0.5}]
    scenario = load_scenario(name, {"particles.clusters": few, "robots.sensors.rays": 8})
    text, assets = scene_xml(scenario)
    model = build_model(scenario)
    assert text == model.to_xml_string()
    assert assets.keys() == model.get_assets().keys()
