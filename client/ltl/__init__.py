"""The LTL phase: the GA that evolves e-puck behaviour sets (the transfer paper's sec. 3.2)."""
