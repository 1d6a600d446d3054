"""The transfer experiment and its statistics, the suite, the diagnostics, the calibration."""
