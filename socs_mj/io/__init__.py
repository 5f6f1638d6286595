"""io: what a run leaves behind. The MCAP log (schema, writer, reader, salvage), replaying
and re-verifying it, and offscreen video.

May import: every layer below it (core, config, sim, control, env)."""
