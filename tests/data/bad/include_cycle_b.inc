# included by include_cycle_a.world, and includes it back
include "include_cycle_a.world"
