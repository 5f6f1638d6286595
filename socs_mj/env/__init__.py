"""env: the episode. The dm_control task and its suite-style load(), the ground-truth
metrics and score, and the roll-out loop that observers watch.

May import: socs_mj.core, socs_mj.config, socs_mj.sim and socs_mj.control."""
