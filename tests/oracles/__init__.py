"""Slow, obviously-correct re-implementations used only as test oracles."""
