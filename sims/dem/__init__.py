"""forcenet's periodic elastic-frictional DEM engine (numba kernels + thin Python).

- ``sims.dem.engine``: the :class:`~sims.dem.engine.DEMEngine` implementing
  :class:`sims.base.Engine` (set-up, stepping, diagnostics, relaxation, checkpoints);
  its snapshot conversions are the mixins of ``sims.dem._snapshot_export`` (state ->
  Snapshot) and ``sims.dem._snapshot_import`` (any static packing -> engine, with the
  pieces of ``sims.dem.restart``);
- ``sims.dem.params``: :class:`~sims.dem.params.DEMParams`, the model parameters;
- ``sims.dem.gas``: :func:`~sims.dem.gas.make_gas`, a random starting gas;
- ``sims.dem.kernels``: the numba kernels on plain arrays (pair list, contact laws,
  walls, integration, the step driver), loaded by ``sims.dem._kernel_loader``;
- ``sims.dem.threads``: the thread-count policy;
- ``sims.dem.reference``: a small pure-numpy implementation of the same time step used
  to verify the kernels.
"""

from sims.dem.engine import DEMEngine, DEMParams

__all__ = ["DEMEngine", "DEMParams", "load_kernels"]


def load_kernels():
    """Import (and compile, on first use) the numba kernels, with the OpenMP settings.

    The engine does this when it first steps; a benchmark calls it first so that the
    wait policy chosen from the machine's load is known before anything is timed.

    Returns
    -------
    module
        ``sims.dem.kernels``.
    """
    from sims.dem._kernel_loader import _kernels

    return _kernels()
