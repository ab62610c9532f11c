"""tankctl: real-time control runtime for the level-tank rig."""

from tankctl.core.provenance import __version__

__all__ = ["__version__"]
