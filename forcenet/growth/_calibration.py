"""Seeded synthetic calibrations of the growth-regression intervals (shared by the
tests and ``examples/calibrate_growth_intervals.py``, which writes the shipped numbers).

- :func:`eiv_coverage` - noisy forces: coverage of the OLS, Deming and SIMEX intervals
  of the Eq. 4 slope, and the mean OLS slope against its predicted attenuated value.
- :func:`spatial_coverage` - contacts of a periodic lattice packing with spatially
  correlated residuals (a Gaussian random field on the box): coverage of the HC3 and
  of the particle-clustered (dyadic) interval with and without its HC3 floor, and of a
  spatial block bootstrap (blocks of cells resampled with replacement) as the
  independent check.

Nothing here is public API; the functions return plain dicts of numbers.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from forcenet.growth._variance import _dyadic_variance, _floor
from forcenet.growth.errors_in_variables import fit_deming_growth, fit_simex_growth
from forcenet.growth.regression import fit_proportional


def _binom_band(p, n, z=3.0):
    """``p +/- z`` binomial SDs for ``n`` trials (the acceptance band of the tests)."""
    h = z * math.sqrt(p * (1 - p) / n)
    return p - h, p + h


# ---------------------------------------------------------------------------------------
# (a) noisy forces
def _random_pairs(rng, n_particles, n_contacts):
    i = rng.integers(0, n_particles, n_contacts)
    j = (i + rng.integers(1, n_particles, n_contacts)) % n_particles
    return np.column_stack([np.minimum(i, j), np.maximum(i, j)])


def eiv_replicate(
    rng, *, n_particles=1000, ratio=0.05, slope=1.0, noise=0.1, scatter=0.2, kind="stated"
):
    """One synthetic increment with noisy forces.

    True reference forces ``xi ~ Exp(1)`` N on ``2 n_particles`` random contacts;
    ``f1 = xi (1 + slope ratio) + scatter ratio xi Z`` (an equation error of the
    DEM's size: R^2 about 0.96 of df on x); measured forces add noise of SD ``noise``
    N (``kind="stated"``) or, ``kind="pegs"``, each is the mean of two sides each with
    relative SD ``noise * sqrt(2)`` of ``xi``, and the variance is estimated per contact
    as ``(f_i - f_j)^2 / 4``.

    Returns
    -------
    dict
        ``f0``, ``f1``, ``var0``, ``var1`` (per contact, N^2), ``pairs``, ``ratio``,
        ``expected_ols`` (the OLS limit ``(b - A/r) / (1 + A)`` of the true noise).
    """
    n = 2 * n_particles
    pairs = _random_pairs(rng, n_particles, n)
    xi = rng.exponential(1.0, n)
    f1t = xi * (1 + slope * ratio) + scatter * ratio * xi * rng.standard_normal(n)
    if kind == "stated":
        s0 = s1 = np.full(n, noise)
        f0 = xi + s0 * rng.standard_normal(n)
        f1 = f1t + s1 * rng.standard_normal(n)
        var0, var1 = s0 * s0, s1 * s1
    elif kind == "pegs":
        side = noise * math.sqrt(2.0)
        a0, b0 = (xi * (1 + side * rng.standard_normal(n)) for _ in range(2))
        a1, b1 = (f1t * (1 + side * rng.standard_normal(n)) for _ in range(2))
        f0, f1 = 0.5 * (a0 + b0), 0.5 * (a1 + b1)
        var0, var1 = 0.25 * (a0 - b0) ** 2, 0.25 * (a1 - b1) ** 2
        s0 = noise * xi
    else:
        raise ValueError(kind)
    A = float(np.sum(s0 * s0) / np.sum(xi * xi))
    return dict(
        f0=f0,
        f1=f1,
        var0=var0,
        var1=var1,
        pairs=pairs,
        ratio=ratio,
        expected_ols=(slope - A / ratio) / (1 + A),
        measured=kind == "pegs",
    )


def eiv_coverage(n_rep=200, *, seed=0, kind="stated", n_sim=20, alpha=0.05, **kw) -> dict:
    """Coverage of the true slope 1 by the OLS (dyadic), Deming and SIMEX intervals.

    Parameters
    ----------
    n_rep : int
        Replicates.
    seed : int
    kind : {"stated", "pegs"}
        See :func:`eiv_replicate`.
    n_sim : int
        SIMEX draws per zeta.
    alpha : float
    **kw
        Passed to :func:`eiv_replicate`.

    Returns
    -------
    dict
        Per method: coverage, mean slope, SD of the slopes, mean SE; and the mean
        predicted OLS limit.
    """
    rng = np.random.default_rng(seed)
    rows = {m: {"cover": [], "slope": [], "se": []} for m in ("ols", "deming", "simex")}
    expected = []
    for _ in range(n_rep):
        d = eiv_replicate(rng, kind=kind, **kw)
        r = d["ratio"]
        expected.append(d["expected_ols"])
        x, y = d["f0"] * r, d["f1"] - d["f0"]
        ols = fit_proportional(x, y, alpha=alpha, pairs=d["pairs"])
        dem = fit_deming_growth(
            d["f0"],
            d["f1"],
            r,
            var_ref=d["var0"],
            var_cur=d["var1"],
            measured=d["measured"],
            alpha=alpha,
            pairs=d["pairs"],
        )
        sim = fit_simex_growth(
            d["f0"],
            d["f1"],
            r,
            var_ref=d["var0"],
            var_cur=d["var1"],
            alpha=alpha,
            pairs=d["pairs"],
            n_sim=n_sim,
            rng=rng,
        )
        for name, est, se, ci in (
            ("ols", ols.slope, ols.se_dyadic, ols.ci_dyadic),
            ("deming", dem.slope, dem.se, dem.ci),
            ("simex", sim.slope, sim.se, sim.ci),
        ):
            rows[name]["cover"].append(ci[0] <= 1.0 <= ci[1])
            rows[name]["slope"].append(est)
            rows[name]["se"].append(se)
    out = {
        "n_rep": n_rep,
        "seed": seed,
        "kind": kind,
        "settings": {"n_sim": n_sim, "alpha": alpha, **kw},
        "expected_ols": float(np.mean(expected)),
    }
    for name, v in rows.items():
        s = np.asarray(v["slope"])
        out[name] = {
            "coverage": float(np.mean(v["cover"])),
            "mean_slope": float(s.mean()),
            "sd_slope": float(s.std(ddof=1)),
            "mean_se": float(np.mean(v["se"])),
        }
    return out


# ---------------------------------------------------------------------------------------
# (b) spatially correlated residuals
def lattice_packing(m=32, *, keep=2.0 / 3.0, seed=0):
    """Contacts of an ``m x m`` periodic lattice packing with triangular topology.

    Particles sit on the unit square lattice of a periodic ``m x m`` box (spacing =
    one particle diameter); each bond to the right, up and up-right neighbour is kept
    with probability ``keep`` (mean contact number ``6 keep``, 4 by default).

    Returns
    -------
    pairs : (n, 2) ndarray of int64
    mid : (n, 2) ndarray of float64
        Contact points (bond midpoints, wrapped into the box), in diameters.
    """
    rng = np.random.default_rng(seed)
    ii, jj = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    pid = ii * m + jj
    pairs, mid = [], []
    for di, dj in ((1, 0), (0, 1), (1, 1)):
        other = ((ii + di) % m) * m + (jj + dj) % m
        mid.append(np.column_stack([(ii + 0.5 * di) % m, (jj + 0.5 * dj) % m]))
        pairs.append(np.column_stack([np.minimum(pid, other), np.maximum(pid, other)]))
    pairs, mid = np.concatenate(pairs), np.concatenate(mid).astype(np.float64)
    k = rng.random(pairs.shape[0]) < keep
    return pairs[k], mid[k]


def _field(rng, m, ell, grid=2):
    """Unit-variance periodic Gaussian random field, correlation ``exp(-r^2 / (4 ell^2))``
    (white noise convolved with a Gaussian of width ``ell``), on a ``grid m`` square."""
    g = grid * m
    k = np.fft.fftfreq(g, d=1.0 / grid)  # wavenumbers in 1/diameter
    kx, ky = np.meshgrid(k, k, indexing="ij")
    kern = np.exp(-2 * (math.pi * ell) ** 2 * (kx * kx + ky * ky))  # FT of the Gaussian
    w = rng.standard_normal((g, g))
    f = np.real(np.fft.ifft2(np.fft.fft2(w) * kern))
    # variance of the convolution: sum of the squared real-space kernel = mean |K|^2
    return f / math.sqrt(float(np.mean(kern * kern)))


def spatial_replicate(rng, pairs, mid, m, *, case, ell=1.0, share=0.5, ratio=0.05, noise=0.3):
    """``(x, y)`` of one synthetic Eq. 4 increment with slope 1 on a fixed packing.

    ``y = x + noise x u`` with ``x = xi ratio``, ``xi ~ Exp(1)`` and a unit-variance
    residual ``u``: ``case="field"`` mixes white noise and a Gaussian random field at
    the contact point (variance share ``share``, correlation length ``ell``
    diameters); ``"particle"`` mixes white noise and the mean of an iid particle
    noise over the contact's two particles (positively correlated contacts of a
    particle); ``"balance"`` subtracts from white noise the mean of it over the
    contacts of each end particle, as force balance would (anti-correlated).
    """
    n = pairs.shape[0]
    x = rng.exponential(1.0, n) * ratio
    w = rng.standard_normal(n)
    if case == "white":
        u = w
    elif case == "field":
        grid = 2
        fld = _field(rng, m, ell, grid)
        cell = np.floor(mid * grid).astype(np.int64) % (grid * m)
        u = math.sqrt(1 - share) * w + math.sqrt(share) * fld[cell[:, 0], cell[:, 1]]
    elif case == "particle":
        z = rng.standard_normal(m * m)
        u = math.sqrt(1 - share) * w + math.sqrt(share) * (
            z[pairs[:, 0]] + z[pairs[:, 1]]
        ) / math.sqrt(2)
    elif case == "balance":
        deg = np.bincount(pairs.ravel(), minlength=m * m)
        s = np.bincount(pairs[:, 0], w, m * m) + np.bincount(pairs[:, 1], w, m * m)
        mean = s / np.maximum(deg, 1)
        u = w - 0.5 * share * (mean[pairs[:, 0]] + mean[pairs[:, 1]])
    else:
        raise ValueError(case)
    return x, x + noise * x * u


def block_bootstrap_se(x, y, frac, k, rng, n_boot=499, alpha=0.05):
    """Spatial block-bootstrap SE of the through-origin slope of ``y`` on ``x``, and the
    t quantile of its interval.

    The unit cell (fractional coordinates ``frac`` of the contact points, wrapped into
    [0, 1)) is cut into ``k x k`` cells; cells are resampled with replacement
    ``n_boot`` times (the slope is a ratio of sums, so a resample is a weighted sum of
    the cells' ``sum x y`` and ``sum x^2``). Returns ``(se, t(k^2 - 1))``.
    """
    cell = np.floor(np.mod(frac, 1.0) * k).astype(np.int64) % k
    cid = cell[:, 0] * k + cell[:, 1]
    nb = k * k
    sxy_c = np.bincount(cid, x * y, nb)
    sxx_c = np.bincount(cid, x * x, nb)
    cnt = rng.multinomial(nb, np.full(nb, 1.0 / nb), size=n_boot).astype(np.float64)
    bb = (cnt @ sxy_c) / (cnt @ sxx_c)
    return float(bb.std(ddof=1)), float(stats.t.ppf(1 - alpha / 2, nb - 1))


def spatial_coverage(
    n_rep=200,
    *,
    case="field",
    ell=1.0,
    share=0.5,
    m=32,
    blocks=(8, 4),
    n_boot=499,
    seed=0,
    alpha=0.05,
) -> dict:
    """Coverage of the true slope 1 by HC3, dyadic (floored and not) and block bootstrap.

    The packing (:func:`lattice_packing`, ``m x m``) is fixed; each replicate draws new
    forces and residuals (:func:`spatial_replicate`). The block bootstrap cuts the box
    into ``k x k`` square cells of contact points (each ``k`` of ``blocks``) and
    resamples cells with replacement (``n_boot`` times); its interval is
    ``b +/- t(cells - 1) se_boot``.

    Returns
    -------
    dict
        Coverage per interval, the SD of the slopes over replicates and the mean SE of
        each interval, the share of replicates where the floor was active, and the
        settings.
    """
    rng = np.random.default_rng(seed)
    pairs, mid = lattice_packing(m, seed=seed)
    n = pairs.shape[0]
    frac = mid / m
    names = ("hc3", "dyadic_floored", "dyadic_unfloored") + tuple(
        f"block_bootstrap_{m / k:g}d" for k in blocks
    )
    cover = {k: [] for k in names}
    ses = {k: [] for k in names}
    slopes, floored = [], []
    for _ in range(n_rep):
        x, y = spatial_replicate(rng, pairs, mid, m, case=case, ell=ell, share=share)
        fit = fit_proportional(x, y, alpha=alpha, pairs=pairs)
        b = fit.slope
        sxx = float(x @ x)
        h = x * x / sxx
        sc = x * (y - b * x) / (1.0 - h) / sxx
        v, n_part = _dyadic_variance(sc, pairs)
        se_u = _floor(math.sqrt(max(v, 0.0)), b)
        td = float(stats.t.ppf(1 - alpha / 2, n_part - 1))
        rows = [
            ("hc3", fit.se, (fit.ci[1] - b) / fit.se),
            ("dyadic_floored", fit.se_dyadic, td),
            ("dyadic_unfloored", se_u, td),
        ]
        for k, name in zip(blocks, names[3:]):
            rows.append((name, *block_bootstrap_se(x, y, frac, k, rng, n_boot, alpha)))
        for k, se, t in rows:
            cover[k].append(abs(b - 1.0) <= t * se)
            ses[k].append(se)
        slopes.append(b)
        floored.append(v < float(sc @ sc))
    sd = float(np.std(slopes, ddof=1))
    return {
        "case": case,
        "ell": ell if case == "field" else None,
        "share": share,
        "n_rep": n_rep,
        "seed": seed,
        "n_contacts": int(n),
        "n_particles": int(m * m),
        "blocks": [f"{k}x{k} cells of {m / k:g} diameters" for k in blocks],
        "n_boot": n_boot,
        "alpha": alpha,
        "sd_slope": sd,
        "floor_active_share": float(np.mean(floored)),
        "coverage": {k: float(np.mean(v)) for k, v in cover.items()},
        "mean_se_over_sd": {k: float(np.mean(v)) / sd for k, v in ses.items()},
    }


# ---------------------------------------------------------------------------------------
# the same check on a DEM increment
def dem_block_check(ref, cur, *, blocks=(16, 8, 4), n_boot=1999, seed=0, which="eq4") -> list:
    """HC3, dyadic (floored and raw) and block-bootstrap SEs of a DEM growth slope.

    ``which="eq4"``: the Eq. 4 regression of :func:`hydrostatic_growth`; ``"eq6"``:
    both Eq. 6 directions of :func:`deviatoric_growth`. Blocks are ``k x k`` cells of
    the contact points' fractional coordinates (midpoints of the branch vectors).

    Returns
    -------
    list of dict
        One per regression: slope, the SEs, and ``block_diameters`` (cell side over
        the mean particle diameter).
    """
    from forcenet.core.matching import match_contacts
    from forcenet.growth.twostate import deviatoric_growth, hydrostatic_growth

    rng = np.random.default_rng(seed)
    m = match_contacts(ref, cur)
    c = ref.contacts
    idx = m.ref_index
    pairs = np.column_stack([c.i[idx], c.j[idx]])
    mid = ref.positions[c.i[idx]] + 0.5 * c.branch[idx]
    frac = ref.box.fractional(mid)
    d_mean = 2.0 * float(np.mean(ref.radii))
    side = math.sqrt(ref.box.area)
    if which == "eq4":
        r = hydrostatic_growth(ref, cur, match=m)
        fits = [("eq4", r.fit, r.x, r.df)]
    else:
        r = deviatoric_growth(ref, cur, match=m)
        fits = [(f"eq6_{d.label}", d.fit, d.x, d.df) for d in r.directions]
    out = []
    for name, fit, x, y in fits:
        sxx = float(x @ x)
        h = x * x / sxx
        sc = x * (y - fit.slope * x) / (1.0 - h) / sxx
        v, _ = _dyadic_variance(sc, pairs)
        row = {
            "regression": name,
            "n": fit.n,
            "slope": fit.slope,
            "se_hc3": fit.se,
            "se_dyadic": fit.se_dyadic,
            "se_dyadic_unfloored": math.sqrt(max(v, 0.0)),
            "block_bootstrap": [],
        }
        for k in blocks:
            se, _ = block_bootstrap_se(x, y, frac, k, rng, n_boot)
            row["block_bootstrap"].append(
                {"cells": f"{k}x{k}", "block_diameters": side / k / d_mean, "se": se}
            )
        out.append(row)
    return out
