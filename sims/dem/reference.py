"""A small pure-numpy implementation of the DEM time step, to verify the kernels.

Same physics and the same leapfrog / Cundall-damping / stress-servo update as
:func:`sims.dem.kernels.run_steps` (without FIRE), written independently and
plainly: all pairs are searched with the Box minimum-image rule every step and the
tangential springs live in a dict keyed by ``(i, j)``. It is O(N^2) per step and
meant for a few dozen particles.
"""

from __future__ import annotations

import numpy as np

from forcenet.core.box import Box

__all__ = ["ReferenceDEM"]


class ReferenceDEM:
    """Reference integrator.

    Parameters
    ----------
    positions : (N, 2) m
    radii : (N,) m
    mass, inertia : (N,) kg, kg m^2
    h : (2, 2) cell matrix, m
    E, kt_ratio, mu, damping, dt : floats (Pa, -, -, -, s)
    mode : 3 ints
        1 = stress-controlled component xx, yy, xy; 0 = strain-controlled.
    target : 3 floats, N/m
        Stress targets of the stress-controlled components.
    rate : 3 floats, 1/s
        Velocity-gradient components of the strain-controlled ones.
    beta, maxstrain : servo gain and strain cap per step
    contact_law : {"linear", "hertz_mindlin"}
        Hertz-Mindlin (``E`` Young's modulus): ``fn = 4/3 E* sqrt(R* ov) ov``,
        ``kt = 8 G* sqrt(R* ov)``, the tangential force (kept in ``spring``, N)
        updated by ``-kt vt dt`` and capped at ``mu fn``.
    poisson : float
        Poisson's ratio (Hertz-Mindlin only).
    """

    def __init__(
        self,
        positions,
        radii,
        mass,
        inertia,
        h,
        *,
        E,
        kt_ratio,
        mu,
        damping,
        dt,
        mode=(0, 0, 0),
        target=(0.0, 0.0, 0.0),
        rate=(0.0, 0.0, 0.0),
        beta=0.1,
        maxstrain=1e-5,
        contact_law="linear",
        poisson=0.3,
    ):
        self.x = np.array(positions, dtype=float)
        self.r = np.array(radii, dtype=float)
        self.m = np.array(mass, dtype=float)
        self.inertia = np.array(inertia, dtype=float)
        self.h = np.array(h, dtype=float)
        self.v = np.zeros_like(self.x)
        self.w = np.zeros_like(self.r)
        self.L = np.zeros((2, 2))
        self.E, self.ktr, self.mu, self.alpha, self.dt = E, kt_ratio, mu, damping, dt
        self.mode = np.array(mode)
        self.target = np.array(target, dtype=float)
        self.rate = np.array(rate, dtype=float)
        self.beta, self.maxstrain = beta, maxstrain
        self.hertz = contact_law == "hertz_mindlin"
        # effective moduli of two identical spheres (docs/contact-laws.md)
        self.Estar = E / (2 * (1 - poisson**2))
        self.Gstar = E / (2 * (1 + poisson)) / (2 * (2 - poisson))
        self.spring: dict[tuple[int, int], float] = {}
        self.stress = np.zeros(3)

    def _box(self):
        h = self.h
        return Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1])

    def forces(self):
        """Contact forces of the current state, without changing it.

        Returns
        -------
        F : (N, 2) ndarray, N/m
            Net contact force on every particle.
        T : (N,) ndarray, N
            Net contact torque on every particle.
        sig : (3,) ndarray, N/m
            Contact stress ``xx, yy, xy`` (pair sum over the cell area).
        kaff : (3,) ndarray, N/m
            Affine stiffness estimate of each component (the servo's gain).
        spring : dict
            ``(i, j)`` -> updated tangential history (elongation m, or force for
            Hertz-Mindlin).
        """
        n = self.x.shape[0]
        box = self._box()
        ii, jj = np.triu_indices(n, k=1)
        d = box.min_image(self.x[jj] - self.x[ii])
        dist = np.linalg.norm(d, axis=1)
        rs = self.r[ii] + self.r[jj]
        touch = dist < rs
        F = np.zeros((n, 2))
        T = np.zeros(n)
        sig = np.zeros(3)
        kaff = np.zeros(3)
        new_spring = {}
        for i, j, dv, dd, r_sum in zip(ii[touch], jj[touch], d[touch], dist[touch], rs[touch]):
            nrm = dv / dd
            t = np.array([-nrm[1], nrm[0]])
            ov = r_sum - dd
            ai, aj = self.r[i] - ov / 2, self.r[j] - ov / 2
            vrel = self.v[j] - self.v[i] + self.L @ dv
            vt = vrel @ t - self.w[i] * ai - self.w[j] * aj
            if self.hertz:
                rad = np.sqrt(self.r[i] * self.r[j] / r_sum * ov)  # contact radius
                kn, kt = 2 * self.Estar * rad, 8 * self.Gstar * rad  # tangent stiffnesses
                fn = 4 / 3 * self.Estar * rad * ov
                ft = self.spring.get((i, j), 0.0) - kt * vt * self.dt
                if abs(ft) > self.mu * fn:
                    ft = np.sign(ft) * self.mu * fn
                s = ft
            else:
                kn = self.E * 2 * self.r[i] * self.r[j] / r_sum
                kt = self.ktr * kn
                s = self.spring.get((i, j), 0.0) + vt * self.dt
                fn = kn * ov
                ft = -kt * s
                if abs(ft) > self.mu * fn:
                    ft = np.sign(ft) * self.mu * fn
                    s = -ft / kt
            new_spring[(i, j)] = s
            f = fn * nrm + ft * t
            F[j] += f
            F[i] -= f
            T[i] += -ai * ft
            T[j] += -aj * ft
            sig += [f[0] * dv[0], f[1] * dv[1], 0.5 * (f[0] * dv[1] + f[1] * dv[0])]
            kaff += [
                (kn * nrm[0] ** 2 + kt * t[0] ** 2) * dv[0] ** 2,
                (kn * nrm[1] ** 2 + kt * t[1] ** 2) * dv[1] ** 2,
                (kn * nrm[0] ** 2 + kt * t[0] ** 2) * dv[1] ** 2,
            ]
        area = self.h[0, 0] * self.h[1, 1]
        return F, T, sig / area, kaff / area, new_spring

    def step(self):
        """Advance one time step ``dt``: forces, cell servo, damped velocity Verlet."""
        dt = self.dt
        F, T, sig, kaff, self.spring = self.forces()
        self.stress = sig
        for a, (r, c) in enumerate(((0, 0), (1, 1), (0, 1))):
            if self.mode[a] == 1:
                err = sig[a] - self.target[a]
                de = self.beta * err / kaff[a] if kaff[a] > 0 else np.sign(err) * self.maxstrain
                self.L[r, c] = np.clip(de, -self.maxstrain, self.maxstrain) / dt
            else:
                self.L[r, c] = self.rate[a]
        self.h = self.h + dt * self.L @ self.h
        a = self.alpha
        vp = self.v + 0.5 * dt * F / self.m[:, None]
        wp = self.w + 0.5 * dt * T / self.inertia
        Fd = F * (1 - a * np.sign(F * vp))
        Td = T * (1 - a * np.sign(T * wp))
        self.v = self.v + dt * Fd / self.m[:, None]
        self.w = self.w + dt * Td / self.inertia
        self.x = self.x + dt * (self.x @ self.L.T + self.v)
