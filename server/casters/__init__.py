"""Ray casting against the scene's segments: one contract (:class:`Caster`), two casters.

``raycast.RayCaster`` is the numpy reference (every ray against every segment);
``fastcast.CompiledCaster`` the compiled grid walk used by default. ``rays.py`` holds the
records both share with the sensors.
"""

from .protocol import Caster

__all__ = ["Caster"]
