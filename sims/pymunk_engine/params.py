"""Parameters of the pymunk engine: :class:`PymunkParams` and its validation."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from forcenet.errors import InputError

__all__ = ["PymunkParams"]


@dataclass(frozen=True)
class PymunkParams:
    """Parameters of :class:`PymunkEngine` (SI or dimensionless).

    Parameters
    ----------
    mu : float
        Disc-disc Coulomb friction coefficient (Chipmunk multiplies the two shapes'
        values, so each disc shape gets ``sqrt(mu)``).
    wall_mu : float
        Disc-wall friction coefficient; 0 gives frictionless walls.
    density : float, kg/m^2
        Areal density of the discs (mass ``density * pi r^2``).
    inertia : float
        Moment of inertia factor, ``I = inertia * m r^2`` (0.5 for a disc).
    iterations : int
        Chipmunk solver iterations per step.
    dt : float
        Time step in units of ``tau = sqrt(m_mean / p)``, the time a mean disc takes
        to move about one diameter under the current target pressure ``p``.
    damping : float
        Fraction of disc velocity kept after one ``tau`` (global viscous damping).
    wall_speed : float
        Wall speed limit in mean diameters per ``tau``.
    wall_mass : float
        Wall mass in units of the mass of the discs along it (``L / d_mean`` mean
        discs).
    slop : float
        Chipmunk collision slop (overlap allowed without correction), mean diameters.
    ke_tolerance : float
        Equilibrium also requires kinetic energy / (N p d_mean^2) below this, times
        ``(unbalanced_ratio / 1e-5)^2`` for criteria looser than 1e-5.
    check_every : int
        Steps between equilibrium checks in :meth:`PymunkEngine.relax`.
    indeterminacy : bool
        Whether :meth:`PymunkEngine.relax` runs the force-indeterminacy diagnostic
        at each equilibrium and stores it in the diagnostics.
    indeterminacy_below : float
        :meth:`PymunkEngine.relax` runs the diagnostic only when the criterion's
        ``unbalanced_ratio`` is at most this (so loose preparation stages skip it).
    indeterminacy_iterations : int
        Iteration count of the second cold re-solve (default 4x ``iterations``).
    indeterminacy_steps : int
        Maximum frozen-geometry steps per re-solve.
    spatial_hash : bool
        Use Chipmunk's spatial hash (cell = max diameter) instead of its BB tree.
        The tree was 1.4-1.7x faster on jammed packings (benchmarks/bench_pymunk.py),
        but a tree rebuilt on resume visits contacts in another order, and in a
        rigid (force-indeterminate) packing the solver order changes the forces; the
        hash resumes to rounding, so it is the default.
    """

    mu: float = 0.5
    wall_mu: float = 0.0
    density: float = 2650.0
    inertia: float = 0.5
    iterations: int = 10
    dt: float = 0.02
    damping: float = 0.5
    wall_speed: float = 0.05
    wall_mass: float = 1.0
    slop: float = 1e-4
    ke_tolerance: float = 1e-12
    check_every: int = 50
    indeterminacy: bool = True
    indeterminacy_below: float = 1e-4
    indeterminacy_iterations: int | None = None
    indeterminacy_steps: int = 5000
    spatial_hash: bool = True

    def __post_init__(self):
        pos = ("density", "inertia", "dt", "wall_speed", "wall_mass", "slop", "ke_tolerance")
        for name in pos:
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"PymunkParams.{name} must be > 0, got {v!r}")
        for name in ("mu", "wall_mu"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"PymunkParams.{name} must be >= 0, got {v!r}")
        if self.mu == 0 and self.wall_mu > 0:
            raise InputError(
                "Chipmunk multiplies the shapes' friction values, so wall_mu > 0 needs mu > 0;"
                f" got mu=0, wall_mu={self.wall_mu!r}"
            )
        if not (0 < self.damping <= 1):
            raise InputError(f"PymunkParams.damping must be in (0, 1], got {self.damping!r}")
        for name in ("iterations", "check_every", "indeterminacy_steps"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise InputError(f"PymunkParams.{name} must be an integer >= 1, got {v!r}")
        it = self.indeterminacy_iterations
        if it is not None and (int(it) != it or it < 1):
            raise InputError(f"PymunkParams.indeterminacy_iterations must be >= 1, got {it!r}")

    def to_dict(self) -> dict:
        """The parameters as a plain dict (the frame metadata records it).

        Returns
        -------
        dict
            Field name -> value.
        """
        return asdict(self)
