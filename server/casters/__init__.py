"""Ray casting against the scene's segments: the numpy reference and the compiled caster."""
