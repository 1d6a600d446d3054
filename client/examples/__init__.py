"""zenstage client/examples."""
