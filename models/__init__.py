"""Bundled MJCF models (models/*.xml), installed as socs_mj.models."""
