"""Calibration of the growth-regression intervals on seeded synthetic data (and a check
on the shipped DEM increments); writes the numbers docs/growth.md quotes.

Two questions:

1. Noisy forces: how far is the Eq. 4 OLS slope biased when the measured forces carry
   noise, and do the Deming and SIMEX slopes of ``hydrostatic_growth(...,
   method="deming"|"simex")`` recover the true slope with nominal 95% coverage?
2. The particle-clustered (dyadic) interval is floored at HC3: coverage of HC3, of the
   dyadic interval with and without the floor, and of a spatial block bootstrap, on a
   periodic lattice packing with correlated residuals (independent, shared per
   particle, anti-correlated as by force balance, a Gaussian random field of
   correlation length 0.5-2 diameters), and the same standard errors on the shipped
   DEM increments.

Usage (about 6 minutes on one core)::

    python examples/calibrate_growth_intervals.py            # writes the JSON below
    python examples/calibrate_growth_intervals.py --markdown  # prints the docs tables

The JSON goes to ``docs/data/calibration/growth_intervals.json`` (``--out``; an
existing file is replaced only with ``--force``). ``tests/test_growth_calibration.py``
checks the tables of docs/growth.md against it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "data" / "calibration" / "growth_intervals.json"
SCHEMA = "forcenet.calibration.growth_intervals/1"

#: The synthetic cases of question 2: (label, spatial_coverage keyword arguments).
SPATIAL_CASES = (
    ("independent", dict(case="white", m=32, share=0.5)),
    ("shared particle noise", dict(case="particle", m=32, share=0.5)),
    ("force-balance anti-correlation", dict(case="balance", m=32, share=1.0)),
    ("random field, 0.5 d", dict(case="field", ell=0.5, m=32, share=0.5)),
    ("random field, 1 d", dict(case="field", ell=1.0, m=32, share=0.5)),
    ("random field, 2 d", dict(case="field", ell=2.0, m=32, share=0.5)),
    ("independent, 64 particles", dict(case="white", m=8, share=0.5)),
    ("force-balance, 64 particles", dict(case="balance", m=8, share=1.0)),
)

#: The synthetic cases of question 1: (label, eiv_coverage keyword arguments).
EIV_CASES = (
    ("stated noise", dict(kind="stated", ratio=0.05, noise=0.1)),
    ("PeGS-like two-sided", dict(kind="pegs", ratio=0.1, noise=0.1)),
)

#: DEM increments of the shipped data: (label, file, ref frame, later frame, test).
DEM_CASES = (
    ("quick-hydrostatic, p 200 -> 210 N/m", "data/quick-hydrostatic.gsd", 2, 3, "eq4"),
    ("quick-isobaric, frames 10 -> 11", "data/quick-isobaric.gsd", 10, 11, "eq6"),
)

REGRESSION = {"eq4": "Eq. 4", "eq6_x": "Eq. 6 x", "eq6_y": "Eq. 6 y"}


def run(n_eiv: int, n_spatial: int, seed: int) -> dict:
    """All three calibrations as one JSON-ready dict."""
    import forcenet
    from forcenet.growth._calibration import dem_block_check, eiv_coverage, spatial_coverage

    out = {
        "schema": SCHEMA,
        "command": f"python examples/calibrate_growth_intervals.py --n-eiv {n_eiv} "
        f"--n-spatial {n_spatial} --seed {seed}",
        "forcenet_version": forcenet.__version__,
        "eiv": [],
        "spatial": [],
        "dem": [],
    }
    for k, (label, kw) in enumerate(EIV_CASES):
        r = eiv_coverage(n_eiv, seed=seed + k, **kw)
        out["eiv"].append({"label": label, **r})
        print(f"eiv {label}: done", file=sys.stderr)
    for k, (label, kw) in enumerate(SPATIAL_CASES):
        r = spatial_coverage(n_spatial, seed=seed + k, **kw)
        out["spatial"].append({"label": label, **r})
        print(f"spatial {label}: done", file=sys.stderr)
    for label, path, k0, k1, test in DEM_CASES:
        with forcenet.open(ROOT / path) as t:
            rows = dem_block_check(t[k0], t[k1], which=test, seed=seed)
        out["dem"].append({"label": label, "file": path, "frames": [k0, k1], "rows": rows})
    return out


def _pc(v: float) -> str:
    return f"{100 * v:.1f}%"


def markdown(res: dict) -> str:
    """The three tables of docs/growth.md, from the JSON (the docs print exactly this)."""
    lines = [
        "| noisy forces | expected OLS limit | OLS (dyadic) | Deming | SIMEX |",
        "|---|---|---|---|---|",
    ]
    for e in res["eiv"]:
        cells = [
            f"{e[m]['mean_slope']:.3f}, coverage {_pc(e[m]['coverage'])}"
            for m in ("ols", "deming", "simex")
        ]
        lines.append(f"| {e['label']} | {e['expected_ols']:.3f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| residuals | HC3 | dyadic (floored) | dyadic, no floor | block bootstrap, 64 cells "
        "| block bootstrap, 16 cells | floor binds |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in res["spatial"]:
        c = s["coverage"]
        boot = [k for k in c if k.startswith("block_bootstrap_")]
        lines.append(
            f"| {s['label']} | {_pc(c['hc3'])} | {_pc(c['dyadic_floored'])} | "
            f"{_pc(c['dyadic_unfloored'])} | {_pc(c[boot[0]])} | {_pc(c[boot[1]])} | "
            f"{_pc(s['floor_active_share'])} |"
        )
    lines += [
        "",
        "| DEM increment | slope | SE: HC3 | dyadic | block bootstrap, 2 / 4 / 8 d cells |",
        "|---|---|---|---|---|",
    ]
    for d in res["dem"]:
        for r in d["rows"]:
            boot = " / ".join(f"{b['se']:.2g}" for b in r["block_bootstrap"])
            lines.append(
                f"| {d['label']}, {REGRESSION[r['regression']]} | {r['slope']:.3f} | "
                f"{r['se_hc3']:.2g} | {r['se_dyadic']:.2g} | {boot} |"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-eiv", type=int, default=1000, help="replicates per noisy-force case")
    p.add_argument("--n-spatial", type=int, default=2000, help="replicates per spatial case")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=OUT, help=f"JSON output (default {OUT})")
    p.add_argument("--force", action="store_true", help="replace an existing --out")
    p.add_argument(
        "--markdown", action="store_true", help="print the docs tables of the existing --out"
    )
    a = p.parse_args(argv)
    if a.markdown:
        print(markdown(json.loads(a.out.read_text())))
        return 0
    for name, v in (("--n-eiv", a.n_eiv), ("--n-spatial", a.n_spatial)):
        if v < 2:
            print(f"error: {name} must be >= 2, got {v}", file=sys.stderr)
            return 2
    if a.out.exists() and not a.force:
        print(f"error: {a.out} exists; pass --force to replace it", file=sys.stderr)
        return 2
    from forcenet.safeio import atomic_open

    res = run(a.n_eiv, a.n_spatial, a.seed)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(res, indent=1, allow_nan=False)  # serialised before the file opens
    with atomic_open(a.out) as fh:
        fh.write(text)
    print(markdown(res))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
