"""RECNA Lab application layer: the CLI, episodes, experiments and the viser lab."""
