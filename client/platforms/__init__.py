"""zenstage client/platforms."""
