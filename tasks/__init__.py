"""Bundled scenario files (tasks/*.toml), installed as socs_mj.tasks."""
