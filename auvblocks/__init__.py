"""auvblocks."""
