"""Formation geometry: the planar arc and the 3D fishing-net cap, behind one interface
(control.geometry.base.FormationGeometry)."""

from socs_mj.config import Scenario
from socs_mj.control.geometry.arc import ArcGeometry
from socs_mj.control.geometry.base import FormationGeometry
from socs_mj.control.geometry.net import NetGeometry


def geometry_for(scenario: Scenario) -> FormationGeometry:
    """The geometry `dims` selects: an arc in 2D, a fishing net in 3D."""
    return NetGeometry(scenario) if scenario.dims == 3 else ArcGeometry(scenario)


__all__ = ["ArcGeometry", "FormationGeometry", "NetGeometry", "geometry_for"]
