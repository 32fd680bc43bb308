"""Example tiltbench plugin (see its pyproject.toml for the entry points)."""
