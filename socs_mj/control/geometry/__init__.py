"""Formation geometry: the planar arc and the 3D fishing-net cap, behind one interface."""
