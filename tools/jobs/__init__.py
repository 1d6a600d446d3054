"""Job execution: where many runs go, ``zenstage serve`` subprocesses, progress lines."""
