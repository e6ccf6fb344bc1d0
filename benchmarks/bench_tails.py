"""Benchmark: xmin scan + tail fits of forcenet.tails against powerlaw.Fit.

Both run on the same data: the minimum-KS xmin scan with the power law over every
distinct value, then maximum-likelihood fits of the families both packages have
(power law, exponential, truncated power law, lognormal, stretched exponential) at
the chosen xmin. Confidence intervals are off on our side (powerlaw computes none).
Writes wall times, their ratio and the agreement of xmin and exponents as JSON.

    python benchmarks/bench_tails.py --json bench_tails.json [--n 100000] [--datasets ...]

powerlaw's scan is quadratic: at n = 1e5 it needs about 3 CPU minutes per data set.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings

import numpy as np

from forcenet import tails
from forcenet.errors import DegenerateDataError

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

SHARED = ("power_law", "exponential", "truncated_power_law", "lognormal", "stretched_exponential")


def dataset(name: str, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if name == "power_law_tail":  # uniform body below 1, alpha = 2.5 tail above
        nb = n // 4
        return np.concatenate(
            [
                rng.uniform(0.1, 1.0, nb),
                tails.sample_family("power_law", (2.5,), n - nb, 1.0, rng=rng),
            ]
        )
    if name == "q_model":  # mean-field q-model law f/<f> ~ Gamma(2, 1/2): exponential tail
        return rng.gamma(2.0, 0.5, n)
    raise ValueError(name)


def _clock():
    # wall time and this process's CPU time: the machine may be shared, and CPU
    # time is the fairer of the two under load
    return np.array([time.perf_counter(), time.process_time()])


def ours(x):
    t0 = _clock()
    scan = tails.find_xmin(x, "power_law", min_tail=1)
    t1 = _clock()
    fits = {}
    for f in SHARED:
        try:
            fits[f] = tails.fit_family(x, f, scan.xmin, alpha=None)
        except DegenerateDataError:  # at a nested family's limit (reported as such)
            fits[f] = None
    t2 = _clock()
    return scan, fits, t1 - t0, t2 - t1


def theirs(x):
    import powerlaw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = _clock()
        fit = powerlaw.Fit(x, verbose=False)
        t1 = _clock()
        for f in SHARED:
            getattr(fit, f)
        t2 = _clock()
    return fit, t1 - t0, t2 - t1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="output JSON file")
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument(
        "--datasets",
        default="power_law_tail",
        help="comma-separated: power_law_tail (default), q_model (exponential tail; "
        "powerlaw caps alpha at 3 there)",
    )
    args = ap.parse_args(argv)
    rows = []
    for name in args.datasets.split(","):
        x = dataset(name, args.n, args.seed)
        scan, fits, ts, tf = ours(x)
        pfit, ps, pf = theirs(x)
        row = {
            "dataset": name,
            "n": int(x.size),
            "forcenet_scan_wall_s": ts[0],
            "forcenet_fits_wall_s": tf[0],
            "forcenet_total_wall_s": ts[0] + tf[0],
            "forcenet_total_cpu_s": ts[1] + tf[1],
            "forcenet_exact_ks_candidates": scan.n_exact,
            "n_candidates": scan.n_candidates,
            "powerlaw_scan_wall_s": ps[0],
            "powerlaw_fits_wall_s": pf[0],
            "powerlaw_total_wall_s": ps[0] + pf[0],
            "powerlaw_total_cpu_s": ps[1] + pf[1],
            "speedup_total_wall": (ps[0] + pf[0]) / (ts[0] + tf[0]),
            "speedup_total_cpu": (ps[1] + pf[1]) / (ts[1] + tf[1]),
            "speedup_scan_wall": ps[0] / ts[0],
            "speedup_fits_wall": pf[0] / tf[0],
            "xmin_forcenet": scan.xmin,
            "xmin_powerlaw": float(pfit.xmin),
            "alpha_forcenet": fits["power_law"].params["alpha"],
            "alpha_powerlaw": float(pfit.power_law.alpha),
            "ks_forcenet": scan.ks,
            "ks_powerlaw_own_definition": float(pfit.power_law.D),
            "forcenet_families_at_limit": [f for f, v in fits.items() if v is None],
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = {
        "benchmark": "tails xmin scan + fits vs powerlaw.Fit",
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu": machine_info(),
        "results": rows,
        "note": "powerlaw's D evaluates the ECDF only at its upper steps, so its KS distance "
        "(and occasionally its xmin) can differ from the exact sup distance used here",
    }
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
