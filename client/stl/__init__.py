"""zenstage client/stl."""
