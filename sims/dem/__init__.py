"""forcenet's periodic elastic-frictional DEM engine (numba kernels + thin Python).

``sims.dem.kernels`` holds the numba kernels on plain arrays, ``sims.dem.engine``
the :class:`~sims.dem.engine.DEMEngine` implementing :class:`sims.base.Engine`, and
``sims.dem.reference`` a small pure-numpy implementation of the same time step used
to verify the kernels.
"""

from sims.dem.engine import DEMEngine, DEMParams

__all__ = ["DEMEngine", "DEMParams"]
