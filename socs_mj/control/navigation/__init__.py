"""Planners on the shared map: the planar grid and the 3D voxels, behind one Protocol."""
