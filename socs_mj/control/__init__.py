"""control: the flock. Perception, the supervisor, exploration, potential fields,
planning, formation geometry (the arc in 2D, the cap in 3D), shape dynamics, the actions
and the controller that ticks them. It sees the world only through sensing.

May import: socs_mj.core, socs_mj.config and socs_mj.sim."""
