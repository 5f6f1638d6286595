"""config: scenario files. The schema (frozen dataclasses), the TOML reader with its
one-line errors, every validation rule, --set overrides, and loading by name or path.

May import: socs_mj.core."""
