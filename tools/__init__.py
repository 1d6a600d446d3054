"""zenstage tools."""
