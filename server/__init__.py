"""zenstage server."""
