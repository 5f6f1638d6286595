"""Planners on the shared map: the planar grid and the 3D voxels, behind one Protocol
(control.navigation.protocol.Navigator)."""

from socs_mj.config import Scenario
from socs_mj.control.navigation import voxel
from socs_mj.control.navigation.grid import GridNavigator
from socs_mj.control.navigation.protocol import Clearance, Navigator
from socs_mj.control.navigation.voxel import VoxelMap, VoxelNavigator
from socs_mj.control.perception import SharedMap


def navigator_for(scenario: Scenario) -> Navigator:
    """The shared map `dims` selects and the planner on it: a planar grid, or voxels."""
    size, reach = scenario.arena.size, scenario.robots.sensors.obstacle_range
    if scenario.dims == 3:
        return VoxelNavigator(VoxelMap(size, reach, voxel.VOXEL, voxel.COARSE), voxel.COARSE)
    return GridNavigator(SharedMap(size, reach))


__all__ = ["Clearance", "GridNavigator", "Navigator", "VoxelNavigator", "navigator_for"]
