"""The interface every engine implements, and the written equilibrium criterion.

Protocols (``sims.protocols``) drive any :class:`Engine` through stress targets and
write a frame each time :meth:`Engine.relax` reports static equilibrium.
"""

from __future__ import annotations

import abc
from dataclasses import asdict, dataclass

import numpy as np

from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

__all__ = ["Equilibrium", "Engine", "StressTarget"]


@dataclass(frozen=True)
class Equilibrium:
    """When a state counts as static equilibrium.

    Parameters
    ----------
    unbalanced_ratio : float
        Upper bound of mean |net force on a particle| / mean |contact force|.
    stress_tolerance : float
        Upper bound of max |sigma_measured - sigma_target| / p_target over the
        stress-controlled components (dimensionless).
    min_steps : int
        Minimum relaxation length (time steps) before equilibrium may be declared.
    max_steps : int
        Give up (raise SimulationError) after this many steps.
    """

    unbalanced_ratio: float = 1e-5
    stress_tolerance: float = 1e-4
    min_steps: int = 200
    max_steps: int = 5_000_000

    def __post_init__(self):
        if not (self.unbalanced_ratio > 0):
            raise InputError(f"unbalanced_ratio must be > 0, got {self.unbalanced_ratio!r}")
        if not (self.stress_tolerance > 0):
            raise InputError(f"stress_tolerance must be > 0, got {self.stress_tolerance!r}")
        if self.min_steps < 0 or self.max_steps <= self.min_steps:
            raise InputError(
                f"need 0 <= min_steps < max_steps, got {self.min_steps}, {self.max_steps}"
            )

    def to_dict(self) -> dict:
        """The criterion as a plain dict (the frame metadata records it).

        Returns
        -------
        dict
            ``unbalanced_ratio``, ``stress_tolerance``, ``min_steps``, ``max_steps``.
        """
        return asdict(self)


@dataclass(frozen=True)
class StressTarget:
    """Target state of the cell, N/m, compression positive.

    Each of ``sxx, syy, sxy`` is a stress target; ``None`` means that component is
    strain-controlled (held at zero strain rate).

    Parameters
    ----------
    sxx : float or None
        Target normal stress along x, N/m, finite and > 0; ``None``: strain-controlled.
    syy : float or None
        Target normal stress along y, N/m, finite and > 0; ``None``: strain-controlled.
    sxy : float or None, default 0.0
        Target shear stress, N/m, finite; ``None``: strain-controlled.

    Raises
    ------
    forcenet.errors.InputError
        When ``sxx`` or ``syy`` is not a finite stress > 0, or ``sxy`` is not finite.
    """

    sxx: float | None
    syy: float | None
    sxy: float | None = 0.0

    def __post_init__(self):
        for name in ("sxx", "syy"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise InputError(f"target {name} must be a stress > 0 N/m, got {v!r}")
        if self.sxy is not None and not np.isfinite(self.sxy):
            raise InputError(f"target sxy must be finite, got {self.sxy!r}")

    @classmethod
    def hydrostatic(cls, p: float) -> StressTarget:
        """The isotropic target ``sxx = syy = p``, ``sxy = 0``.

        Parameters
        ----------
        p : float
            Pressure, N/m, finite and > 0.

        Returns
        -------
        StressTarget
            The target.
        """
        return cls(p, p, 0.0)

    def matrix(self) -> np.ndarray:
        """(2, 2) target tensor with NaN for strain-controlled components.

        Returns
        -------
        numpy.ndarray
            ``[[sxx, sxy], [sxy, syy]]``, N/m, shape ``(2, 2)``.
        """
        nan = float("nan")
        xx = nan if self.sxx is None else self.sxx
        yy = nan if self.syy is None else self.syy
        xy = nan if self.sxy is None else self.sxy
        return np.array([[xx, xy], [xy, yy]])


class Engine(abc.ABC):
    """A 2D disc engine that protocols can drive.

    Subclasses: ``sims.dem.engine.DEMEngine``, ``sims.pymunk_engine.PymunkEngine``.
    """

    name: str = "engine"

    @abc.abstractmethod
    def set_target(self, target: StressTarget) -> None:
        """Set the stress (or strain-rate) targets the cell/walls servo towards.

        Parameters
        ----------
        target : StressTarget
            The stress components to servo to, N/m (``None``: strain-controlled).
        """

    @abc.abstractmethod
    def relax(self, criterion: Equilibrium, progress=None) -> dict:
        """Integrate until ``criterion`` holds; return the diagnostics dict
        (``unbalanced_ratio``, ``stress_error``, ``steps``, ...). Raises
        ``forcenet.errors.SimulationError`` if ``max_steps`` is exceeded.

        Parameters
        ----------
        criterion : Equilibrium
            When the state counts as static equilibrium, and the step budget.
        progress : callable, optional
            Called with the diagnostics while relaxing (a progress display); ``None``
            shows nothing.

        Returns
        -------
        dict
            The diagnostics of the relaxed state.
        """

    @abc.abstractmethod
    def snapshot(self) -> Snapshot:
        """The current state as a forcenet Snapshot (with diagnostics and metadata)."""

    @abc.abstractmethod
    def state_dict(self) -> dict:
        """Everything needed to resume bit-for-bit (arrays and scalars)."""

    @abc.abstractmethod
    def load_state_dict(self, state: dict) -> None:
        """Restore a state produced by :meth:`state_dict`.

        Parameters
        ----------
        state : dict
            Arrays and scalars as :meth:`state_dict` returns them.
        """
