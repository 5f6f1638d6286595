"""core: the lowest layer. Polygons and rays, small vector helpers, typed events and the
bundled resource files: pure functions and records that know nothing of scenarios.

May import: numpy, scipy, numba (compiled per-tick queries) and the standard library only."""
