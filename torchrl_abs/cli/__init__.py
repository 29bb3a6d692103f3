"""Command lines of the recipes (``recipes/*.py`` are thin wrappers around these)."""
