"""zenstage server/sim/models: one file per model kind."""
