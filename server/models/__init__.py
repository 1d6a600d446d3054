"""zenstage server/models."""
