"""freewalk: a portable walking locomotion interface for virtual reality.

Laser mapping and localisation (dissertation Ch. III-IV), foot and head inertial
locomotion (Ch. V), redirected walking with a laser potential field (Ch. VI),
and the integrated per-frame runtime.  Frames and units: docs/conventions.md.
"""

from freewalk.errors import FreewalkError

__version__ = "0.1.0"
__all__ = ["FreewalkError", "__version__"]
