"""sim: the simulated world. The MJCF scene built from a scenario, the MuJoCo physics
with its vectorised views, the particles behaviour and the initial layout.

May import: socs_mj.core and socs_mj.config."""
