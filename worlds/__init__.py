"""zenstage worlds."""
