"""The benchmarks of ``zenstage bench``."""
