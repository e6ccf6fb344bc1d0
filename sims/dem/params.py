"""DEMParams: the model and integrator parameters of the DEM engine (SI units)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from forcenet.errors import InputError

__all__ = ["CONTACT_LAWS", "ENGINE_NAME", "DEMParams"]

#: The engine name written into every snapshot's metadata (``metadata["engine"]``).
ENGINE_NAME = "forcenet-dem"
CONTACT_LAWS = ("linear", "hertz_mindlin")


@dataclass(frozen=True)
class DEMParams:
    """Parameters of the DEM model and integrator (SI units).

    Parameters
    ----------
    E : float, Pa (N/m^2)
        Contact modulus, ``kn = E 2 r1 r2 / (r1 + r2)`` (N/m). Paper: 1e9.
    kt_ratio : float
        ``kt / kn``. Paper: 1.
    mu : float
        Coulomb friction coefficient. Paper: 0.5.
    density : float, kg/m^3
        Particle density (quasi-static results do not depend on it).
    inertia : {"sphere", "disc"}
        Mass and moment of inertia of a sphere (``4/3 pi r^3 rho``, ``2/5 m r^2``,
        YADE's convention for 2D runs) or of a unit-thickness disc (``pi r^2 rho``,
        ``1/2 m r^2``).
    damping : float
        Cundall local non-viscous damping coefficient, ``0 <= damping < 1``.
    viscous : float
        Viscous normal damping ratio (fraction of critical), ``>= 0``.
    dt_safety : float
        Time step ``dt = dt_safety * sqrt(min m / max kn)``.
    skin : float
        Verlet-list skin as a fraction of the smallest radius.
    servo_gain : float
        Stress servo: strain increment per step ``servo_gain * error / K_affine``.
    max_strain_step : float
        Largest cell strain increment per step (sets the compaction rate of a gas).
    relax_method : {"fire", "cundall"}
        Relaxation to equilibrium: FIRE (inertial, with ``fire_damping`` local
        damping) or plain Cundall local damping.
    fire_dtmax : float
        Largest FIRE time step as a multiple of ``dt``.
    fire_damping : float
        Local damping used together with FIRE.
    wall_mu : float
        Coulomb coefficient of the flat walls of non-periodic axes (0: frictionless).
    overlap_limit : float
        Blow-up if an overlap exceeds this fraction of the smaller radius.
    velocity_limit : float
        Blow-up if a particle moves more than this fraction of the smallest radius
        in one step.
    check_interval : int
        Steps between equilibrium checks.
    contact_law : {"linear", "hertz_mindlin"}
        ``"linear"`` (default): the springs above. ``"hertz_mindlin"``: Hertz normal
        force of spheres ``fn = 4/3 E* sqrt(R*) overlap^(3/2)`` and Mindlin's no-slip
        tangential stiffness ``kt = 8 G* sqrt(R* overlap)``, the tangential force
        updated incrementally with the current ``kt`` (LAMMPS ``hertz/material`` +
        ``tangential mindlin/force``, YADE ``Law2_ScGeom_MindlinPhys_Mindlin``); ``E``
        is then Young's modulus, ``E* = E / (2 (1 - poisson^2))``,
        ``G* = E / (4 (2 - poisson) (1 + poisson))``, ``R* = r1 r2 / (r1 + r2)``, and
        ``kt_ratio`` is not used. See docs/contact-laws.md.
    poisson : float
        Poisson's ratio of the Hertz-Mindlin law, ``-1 < poisson < 0.5`` (unused by
        the linear law; then not written into ``to_dict()``, so linear trajectories
        are byte-identical to those written before the option existed).
    """

    E: float = 1e9
    kt_ratio: float = 1.0
    mu: float = 0.5
    density: float = 2650.0
    inertia: str = "sphere"
    damping: float = 0.7
    viscous: float = 0.0
    dt_safety: float = 0.3
    skin: float = 0.15
    servo_gain: float = 0.01
    max_strain_step: float = 2e-5
    relax_method: str = "cundall"
    fire_dtmax: float = 2.0
    fire_damping: float = 0.1
    wall_mu: float = 0.0
    overlap_limit: float = 0.1
    velocity_limit: float = 0.05
    check_interval: int = 200
    contact_law: str = "linear"
    poisson: float = 0.3

    def __post_init__(self):
        def pos(name):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a finite number > 0, got {v!r}")

        for name in (
            "E",
            "kt_ratio",
            "density",
            "dt_safety",
            "skin",
            "servo_gain",
            "max_strain_step",
            "fire_dtmax",
            "overlap_limit",
            "velocity_limit",
        ):
            pos(name)
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"mu must be >= 0, got {self.mu!r}")
        if not (math.isfinite(self.wall_mu) and self.wall_mu >= 0):
            raise InputError(f"wall_mu must be >= 0, got {self.wall_mu!r}")
        for name in ("damping", "fire_damping"):
            v = getattr(self, name)
            if not (0 <= v < 1):
                raise InputError(f"{name} must lie in [0, 1), got {v!r}")
        if not (math.isfinite(self.viscous) and self.viscous >= 0):
            raise InputError(f"viscous must be >= 0, got {self.viscous!r}")
        if self.inertia not in ("sphere", "disc"):
            raise InputError(f"inertia must be 'sphere' or 'disc', got {self.inertia!r}")
        if self.relax_method not in ("fire", "cundall"):
            raise InputError(f"relax_method must be 'fire' or 'cundall', got {self.relax_method!r}")
        if self.dt_safety > 1.0:
            raise InputError(f"dt_safety must be <= 1, got {self.dt_safety!r}")
        if int(self.check_interval) != self.check_interval or self.check_interval < 1:
            raise InputError(f"check_interval must be an integer >= 1, got {self.check_interval!r}")
        if self.contact_law not in CONTACT_LAWS:
            raise InputError(
                f"contact_law must be one of {list(CONTACT_LAWS)}, got {self.contact_law!r}"
            )
        nu = self.poisson
        if not (isinstance(nu, (int, float)) and math.isfinite(nu) and -1.0 < nu < 0.5):
            raise InputError(f"poisson must lie in (-1, 0.5), got {nu!r}")

    @property
    def hertz_moduli(self) -> tuple[float, float]:
        """Effective moduli ``(E*, G*)`` (Pa) of two identical Hertz-Mindlin spheres."""
        nu = float(self.poisson)
        return self.E / (2.0 * (1.0 - nu * nu)), self.E / (4.0 * (2.0 - nu) * (1.0 + nu))

    def to_dict(self) -> dict:
        """The parameters as a plain dict (the frame metadata records it).

        Returns
        -------
        dict
            Field name -> value; ``contact_law`` and ``poisson`` only for Hertz-Mindlin
            (linear metadata keeps its keys).
        """
        d = asdict(self)
        if self.contact_law == "linear":
            # keys of the other law only when it is used: linear metadata unchanged
            del d["contact_law"], d["poisson"]
        return d

    def replace(self, **kw) -> DEMParams:
        """A copy with some fields changed (validated like a new instance).

        Parameters
        ----------
        **kw
            Field names and their new values, in the units of the fields above.

        Returns
        -------
        DEMParams
            The new parameters.

        Raises
        ------
        forcenet.errors.InputError
            When a name is not a field, or a new value is refused by validation.
        """
        unknown = set(kw) - {f.name for f in fields(self)}
        if unknown:
            raise InputError(
                f"unknown DEM parameter(s) {sorted(unknown)}; expected one of "
                f"{[f.name for f in fields(self)]}"
            )
        d = self.to_dict()
        d.update(kw)
        return DEMParams(**d)
