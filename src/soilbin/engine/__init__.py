"""The DEM solver for cohesive soil: no file I/O, no plotting, no knowledge of tillage.

Public entry points: :class:`~soilbin.engine.simulation.Simulation`,
:class:`~soilbin.engine.state.Particles`, the particle factory functions in
:mod:`soilbin.engine.factory`, and the geometry types in :mod:`soilbin.engine.walls`.
"""

from soilbin.engine.options import ContactOptions
from soilbin.engine.state import Particles

__all__ = ["ContactOptions", "Particles"]
