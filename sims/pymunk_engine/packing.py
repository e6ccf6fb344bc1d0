"""Compressing a pymunk gas to a static packing, and the :mod:`sims.presets` hooks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from forcenet.errors import InputError
from sims.base import Equilibrium, StressTarget
from sims.pymunk_engine.engine import PymunkEngine
from sims.pymunk_engine.params import PymunkParams

__all__ = ["prepare", "preset_params", "make_preset_engine"]


def prepare(
    n: int,
    p: float,
    *,
    params: PymunkParams | None = None,
    seed: int | None = None,
    criterion: Equilibrium | None = None,
    prep_mu: float | None = None,
    rmin: float = 0.75e-3,
    rmax: float = 1.2e-3,
    weighting: str = "r3",
    packing_fraction: float = 0.35,
    aspect: float = 1.0,
    gas_speed: float = 0.0,
    progress=None,
) -> PymunkEngine:
    """Random gas compressed by the walls to a static packing at pressure ``p``.

    Parameters
    ----------
    n : int
        Number of discs.
    p : float, N/m
        Target wall stress on all four walls (hydrostatic).
    params : PymunkParams, optional
    seed : int, optional
        Seeds the gas (positions, radii, initial velocities).
    criterion : Equilibrium, optional
    prep_mu : float, optional
        Friction used while compressing (lower gives a denser packing); the final
        relaxation uses ``params.mu``.
    rmin, rmax, weighting, packing_fraction, aspect
        See :func:`random_gas`.
    gas_speed : float
        Initial rms disc speed, mean diameters per ``tau``.
    progress : callable, optional
        Called with the diagnostics at every equilibrium check.

    Returns
    -------
    PymunkEngine
        At static equilibrium under ``p``; its last relax diagnostics are in
        ``engine.snapshot().diagnostics``.

    Raises
    ------
    forcenet.errors.InputError
        When ``p`` is not a finite stress > 0, or a gas parameter is invalid.
    forcenet.errors.SimulationError
        When a relaxation reaches no equilibrium within ``criterion.max_steps``.
    """
    if not (np.isfinite(p) and p > 0):
        raise InputError(f"p must be a stress > 0 N/m, got {p!r}")
    params = params or PymunkParams()
    crit = criterion or Equilibrium()
    target = StressTarget.hydrostatic(float(p))
    eng = PymunkEngine.from_gas(
        n,
        params=params,
        rmin=rmin,
        rmax=rmax,
        weighting=weighting,
        packing_fraction=packing_fraction,
        aspect=aspect,
        target=target,
        seed=seed,
        gas_speed=gas_speed,
    )
    if prep_mu is not None and prep_mu != params.mu:
        eng.set_friction(prep_mu, min(params.wall_mu, prep_mu) if prep_mu > 0 else 0.0)
        saved = eng.params.indeterminacy
        eng.params = replace(eng.params, indeterminacy=False)
        eng.relax(
            replace(
                crit,
                unbalanced_ratio=max(crit.unbalanced_ratio, 1e-3),
                stress_tolerance=max(crit.stress_tolerance, 1e-2),
            ),
            progress,
        )
        eng.set_friction(params.mu, params.wall_mu)
        eng.params = replace(eng.params, indeterminacy=saved)
    eng.relax(crit, progress)
    return eng


def preset_params(cfg: dict) -> PymunkParams:
    """PymunkParams from a :mod:`sims.presets` configuration.

    Keys of ``cfg["params"]`` that are PymunkParams fields are used (``mu`` among
    them); the elastic DEM keys (``E``, ``kt_ratio``) have no meaning for rigid
    discs and are ignored.

    Parameters
    ----------
    cfg : dict
        A preset configuration (:func:`sims.presets.get_preset`).

    Returns
    -------
    PymunkParams
        The parameters (defaults for the keys ``cfg`` does not set).

    Raises
    ------
    forcenet.errors.InputError
        When ``PymunkParams`` refuses the parameters.
    """
    names = set(PymunkParams.__dataclass_fields__)
    kw = {k: v for k, v in dict(cfg.get("params", {})).items() if k in names}
    try:
        return PymunkParams(**kw)
    except TypeError as exc:  # pragma: no cover - names are filtered above
        raise InputError(f"bad pymunk parameters: {exc}") from None


def make_preset_engine(cfg: dict, seed: int) -> PymunkEngine:
    """The pymunk engine holding the initial gas of a :mod:`sims.presets` configuration.

    Parameters
    ----------
    cfg : dict
        A preset configuration with ``engine = "pymunk"``
        (:func:`sims.presets.get_preset`).
    seed : int
        Seed of the radii, positions and velocities.

    Returns
    -------
    PymunkEngine
        The engine, its target the preparation pressure (N/m).
    """
    g = cfg["grading"]
    eng = PymunkEngine.from_gas(
        cfg["n"],
        params=preset_params(cfg),
        rmin=g["rmin"],
        rmax=g["rmax"],
        weighting=g["weighting"],
        packing_fraction=min(0.45, float(cfg.get("gas_packing_fraction", 0.35))),
        target=StressTarget.hydrostatic(float(cfg["prepare"]["pressure"])),
        seed=int(seed),
    )
    eng.metadata.update(
        {"seed": int(seed), "preset": cfg.get("name"), "grading": g, "n_particles": int(cfg["n"])}
    )
    return eng
