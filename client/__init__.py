"""zenstage client."""
