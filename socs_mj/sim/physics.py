"""MuJoCo physics of a SOCS scene, with named, vectorised accessors.

Robots come first in the model and particles second (socs_mj.sim.scene), so every
accessor is a reshaped view of a contiguous block of qpos, qvel, qfrc_applied,
ctrl or sensordata: no per-joint lookups in the control loop.

Rangefinders are the expensive sensors, and the controller reads them only once
per control tick, so `step(n)` runs the first n-1 substeps with sensors disabled.
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from socs_mj.config import Scenario
from socs_mj.sim.scene import scene_xml

SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


class SocsPhysics(dm_mujoco.Physics):
    """Physics with robot, particle and rangefinder views."""

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SocsPhysics:
        model = wrapper.MjModel.from_xml_string(*scene_xml(scenario))
        # No midphase: the static world is a few walls and prisms, which every robot and
        # particle is tested against each step, and testing them one by one is faster
        # than walking their bounding-volume tree (20 % of paper_fig8's physics, 40 % at
        # 2,000 particles, 10-15 % in a cluttered "large" workspace). MuJoCo sorts the
        # contacts either way: the runs are bit-identical.
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
        with model.disable("contact"):  # see reset: every body starts at the origin
            physics = cls.from_model(model)
        physics.bind_layout(scenario)
        return physics

    def reset(self, keyframe_id=None) -> None:
        """dm_control's reset, with contacts off for its forward pass.

        After a reset every robot and particle sits at the origin, all overlapping:
        that pass would make a contact for every robot-particle pair (85,000 with 40
        robots and 2,000 particles, beyond any arena sized for a run) only for the
        task to move them apart and compute the state again (SocsTask's
        initialize_episode, then dm_control's after_reset).
        """
        with self.model.disable("contact"):
            super().reset(keyframe_id)

    def bind_layout(self, scenario: Scenario) -> None:
        """Cache the block views; checks the builder's ordering once."""
        self.legacy_step = False
        dims = scenario.dims
        n, m, k = scenario.robots.count, scenario.particles_total, scenario.robots.sensors.rays
        self.n_robots, self.n_particles, self.n_rays, self.dims = n, m, k, dims
        model = self.model.ptr
        axes = "xyz"[:dims]
        robot_joints = [model.joint(f"robot{i}/{axis}").id for i in range(n) for axis in axes]
        particle_joints = [model.joint(f"particle{j}/{axis}").id for j in range(m) for axis in axes]
        joint_ids = robot_joints + particle_joints
        if joint_ids != list(range(len(joint_ids))) or model.nq != len(joint_ids):
            raise RuntimeError("scene layout: robot and particle joints are not contiguous")
        first_sensor = model.sensor("robot0/range0").id
        if first_sensor != 0 or model.nsensordata != n * k:
            raise RuntimeError("scene layout: rangefinders are not the only sensors")
        self._views()
        self.bind_contact_groups()

    def _views(self) -> None:
        n, m, k, d = self.n_robots, self.n_particles, self.n_rays, self.dims
        data = self.data.ptr
        split = d * n
        self.robot_qpos = data.qpos[:split].reshape(n, d)
        self.robot_qvel = data.qvel[:split].reshape(n, d)
        self.particle_qpos = data.qpos[split:].reshape(m, d)
        self.particle_qvel = data.qvel[split:].reshape(m, d)
        self.particle_force = data.qfrc_applied[split:].reshape(m, d)
        self.robot_ctrl = data.ctrl.reshape(n, d)
        self.range_data = data.sensordata.reshape(n, k)
        self.particle_damping = float(self.model.ptr.dof_damping[split]) if m else 0.0
        self.options = self.model.ptr.opt
        self.warning_counts = self.data.warning.number  # what check_invalid_state compares
        self.mjdata = data  # MuJoCo's own data, as the views above read it

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` substeps with sensors off, then read the sensors once.

        mj_step evaluates sensors before it integrates, so the rangefinders are
        computed after the last substep (kinematics, then the position-stage
        sensors) to describe the state the controller will see. Only a tick whose
        warning counts changed goes through dm_control's invalid-state check
        (_check_warnings): its context manager and numpy calls cost more than a
        comparison of the counts' bytes.
        """
        model, data, options = self.model.ptr, self.data.ptr, self.options
        before = self.warning_counts.tobytes()
        flags = options.disableflags
        options.disableflags = flags | SENSORS_OFF
        try:
            mujoco.mj_step(model, data, nstep)
        finally:
            options.disableflags = flags
        mujoco.mj_kinematics(model, data)
        mujoco.mj_sensorPos(model, data)
        if self.warning_counts.tobytes() != before:
            self._check_warnings(before)

    def _check_warnings(self, before: bytes) -> None:
        """dm_control's check_invalid_state over the tick just run: the counts are put
        back as they were before it, then set to now inside the check, which so raises
        its PhysicsError (or logs under suppress_physics_errors) for those that grew."""
        counts = self.warning_counts
        now = counts.copy()
        counts[:] = np.frombuffer(before, counts.dtype)
        with self.check_invalid_state():
            counts[:] = now

    def time(self) -> float:
        """Episode time in seconds: dm_control's, read off MuJoCo's own data (its
        wrapper's two property lookups were most of the call, several times a tick)."""
        return self.mjdata.time

    def robot_xy(self) -> np.ndarray:
        return self.robot_qpos

    def robot_velocity(self) -> np.ndarray:
        return self.robot_qvel

    def particle_xy(self) -> np.ndarray:
        return self.particle_qpos

    def particle_velocity(self) -> np.ndarray:
        return self.particle_qvel

    def ranges(self) -> np.ndarray:
        """(N, K) rangefinder distances; R_obs (the sensor's cutoff) where nothing was hit."""
        return self.range_data

    def set_robot_velocity(self, velocity: np.ndarray) -> None:
        self.robot_ctrl[:] = velocity

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by name, only those that occurred."""
        counts = {}
        for index, warning in enumerate(self.data.ptr.warning):
            if warning.number:
                counts[mujoco.mjtWarning(index).name] = int(warning.number)
        return counts

    def bind_contact_groups(self) -> None:
        """Geom ids of robot shells and of static obstacles/walls, for penetration checks."""
        model = self.model.ptr
        names = [model.geom(i).name for i in range(model.ngeom)]
        self.robot_geom = np.array([n.endswith("/shell") and n.startswith("robot") for n in names])
        self.static_geom = np.array(
            [n.startswith(("obstacle", "wall", "surface")) or n == "floor" for n in names]
        )

    def robot_penetration(self) -> float:
        """Deepest current penetration of a robot into an obstacle or wall (m, >= 0)."""
        data = self.data.ptr
        if data.ncon == 0:  # nearly every tick: read before building the contact arrays
            return 0.0
        contact = data.contact
        g1, g2 = contact.geom1, contact.geom2
        pair = (self.robot_geom[g1] & self.static_geom[g2]) | (
            self.robot_geom[g2] & self.static_geom[g1]
        )
        return float(max(0.0, -contact.dist[pair].min())) if pair.any() else 0.0
