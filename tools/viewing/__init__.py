"""Watching a run: the Rerun view, MCAP recordings and their replay."""
