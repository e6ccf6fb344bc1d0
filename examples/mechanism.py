"""The mechanism of preferential growth, tested: Eq. 4 / Eq. 6 slopes predicted from the
jammed state and the linear response integrated along the compression path, against
the DEM.

For every member (seed) of the jam-ratio study and of the two control studies
(``examples/studies/mechanism-mu0.toml``: friction off throughout;
``examples/studies/mechanism-kt001.toml``: kt/kn = 0.01), the first frame of its
trajectory (the frictionless jam after friction is switched on and the packing relaxed
at the jam pressure) is moved along the member's own stress path - every later frame
is a waypoint, its measured stress the target - by
:func:`forcenet.stiffness.predict_growth` (sub-steps of at most 5% of p, geometry,
tangential springs, sliding and opened contacts updated after each). On the predicted
states the Eq. 4 and Eq. 6 regressions run on the frames the member's DEM tests used
(its ``*.tests.json``); the same functions on the DEM frames give the simulated
slopes (checked against the member's test results). A member whose prediction fails
(the network of a frictionless, isostatic jam collapses under the first sub-steps) is
recorded with the error and left out of the predicted pooling. Beside it, the same
regressions on the one-step response of the DEM reference frame itself (the response
at the reference without the history integrated from the jam).

Per level (>= 4 seeds): the slopes pooled over seeds by random effects
(:func:`forcenet.pooling.pool`, modified HKSJ interval), the paired-by-seed difference
predicted - DEM with its t interval (k - 1 dof), and the state of the packing at the
jam and at the Eq. 4 / Eq. 6 reference frames, DEM and predicted: contacts, coordination number
of the non-rattlers, CV of |f|, quantiles of |ft| / (mu fn) and the share at the
Coulomb limit (means over seeds; :func:`forcenet.stiffness.mobilisation`).

Usage::

    python examples/mechanism.py --out docs/data/mechanism.json [--force]
        [--study jam-ratio=runs/jam-ratio --study mechanism-mu0=runs/mechanism-mu0 ...]

Writes the JSON and, beside it, ``mechanism.md`` (the tables of the docs section, made
from the JSON). Needs the study runs (``forcenet study run examples/studies/X.toml --out
runs/X``); about 2-5 s of analysis per member on one core.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import forcenet
from forcenet.safeio import atomic_open
from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth import deviatoric_growth, hydrostatic_growth
from forcenet.pooling import mean_interval, pool
from forcenet.stiffness import mobilisation, predict_growth

ROOT = Path(__file__).resolve().parents[1]
STUDIES = (
    ("jam-ratio", "runs/jam-ratio"),
    ("mechanism-mu0", "runs/mechanism-mu0"),
    ("mechanism-kt001", "runs/mechanism-kt001"),
)
SLOPES = ("eq4", "eq6_x", "eq6_y")
TESTS = {
    "eq4": "hydrostatic_growth",
    "eq6_x": "deviatoric_growth_x",
    "eq6_y": "deviatoric_growth_y",
}
#: Studies whose Eq. 6 increment is not used: without friction the packing flows on the
#: isobaric ramp (q/p = 0.1 is above the yield of frictionless discs), so its Eq. 6
#: frames are not two states of one packing; the members' Eq. 6 test results are kept
#: in the JSON (``eq6_excluded``) to show it.
EQ4_ONLY = ("mechanism-mu0",)
REL_STEP = 0.05
QUANTILES = (0.5, 0.9, 0.99)


def _fail(msg: str) -> None:
    print(f"mechanism.py: error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def _member_tests(path: Path) -> dict:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        _fail(
            f"cannot read the member's tests {path}: {e}; expected the JSON that "
            "'forcenet study run' writes"
        )
    return {t["name"]: t for t in d.get("tests", [])}


def _frames(tests: dict, key: str):
    t = tests.get(TESTS[key])
    if t is None or t.get("status") != "ok":
        return None
    a, b = t["frames"]
    return int(a), int(b)


def _state(snap, mu) -> dict:
    m = mobilisation(snap, mu=mu, quantiles=QUANTILES)
    return {
        "z": m.z,
        "n_contacts": m.n_contacts,
        "force_cv": m.force_cv,
        "mobilised_quantiles": list(m.mobilised),
        "mean_mobilised": m.mean_mobilised,
        "at_limit": m.at_limit,
        "mean_ft_over_fn": m.mean_ft_over_fn,
    }


def analyse_member(gsd: Path, tests_json: Path, *, eq6_used: bool = True) -> dict:
    """DEM and predicted slopes and states of one member."""
    tests = _member_tests(tests_json)
    eq4 = _frames(tests, "eq4")
    eq6 = _frames(tests, "eq6_x")
    excluded = None
    if not eq6_used:
        t6 = tests.get(TESTS["eq6_x"], {})
        excluded = {
            "status": t6.get("status"),
            "reason": t6.get("reason"),
            "estimate": t6.get("estimate"),
        }
        eq6 = None
    with forcenet.open(gsd) as t:
        frames = [t[k] for k in range(len(t))]
    mu = float(frames[0].metadata["params"]["mu"])
    out = {
        "member": gsd.stem,
        "eq4_frames": eq4,
        "eq6_frames": eq6,
        "mu": mu,
        "kt_ratio": float(frames[0].metadata["params"]["kt_ratio"]),
        "eq6_excluded": excluded,
        "dem": {},
        "pred": {},
        "states": {},
        "path": None,
        "prediction_error": None,
    }
    # DEM slopes, the regressions of the member's tests
    if eq4 is not None:
        f = hydrostatic_growth(frames[eq4[0]], frames[eq4[1]]).fit
        out["dem"]["eq4"] = {"slope": f.slope, "se": f.se}
    if eq6 is not None:
        r = deviatoric_growth(frames[eq6[0]], frames[eq6[1]])
        for axis, d in zip("xy", r.directions):
            out["dem"][f"eq6_{axis}"] = {"slope": d.fit.slope, "se": d.fit.se}
    for key, v in out["dem"].items():
        ex = tests[TESTS[key]]["exact"]["estimate"]
        if not math.isclose(v["slope"], ex, rel_tol=1e-9, abs_tol=1e-12):
            _fail(f"{tests_json}: {key} recomputed {v['slope']!r} != the member's test {ex!r}")
    t0 = time.perf_counter()
    try:
        g = predict_growth(frames[0], frames[1:], eq4=eq4, eq6=eq6, rel_step=REL_STEP)
    except (DegenerateDataError, InputError) as e:
        # e.g. a frictionless (isostatic) jam whose network collapses under the increment
        out["seconds"] = time.perf_counter() - t0
        out["prediction_error"] = f"{type(e).__name__}: {e}"
        g = None
    else:
        out["seconds"] = time.perf_counter() - t0
        out["pred"] = {k: {"slope": v["slope"], "se": v["se"]} for k, v in g.slopes.items()}
        p = g.path
        out["path"] = {
            "n_solves": p.n_solves,
            "n_not_converged": p.n_not_converged,
            "n_opened": p.n_opened,
            "max_residual": p.max_residual,
        }
    # the same regressions on the one-step response of the DEM reference frame: the
    # response at the reference alone, without the history integrated from the jam
    out["pred_ref"] = {}
    for key, pair in (("eq4", eq4), ("eq6", eq6)):
        if pair is None:
            continue
        try:
            kw = {"eq4": (0, 1)} if key == "eq4" else {"eq6": (0, 1)}
            g1 = predict_growth(frames[pair[0]], [frames[pair[1]]], rel_step=REL_STEP, **kw)
        except (DegenerateDataError, InputError) as e:
            out.setdefault("pred_ref_errors", []).append(f"{key}: {type(e).__name__}: {e}")
            continue
        out["pred_ref"].update(
            {k: {"slope": v["slope"], "se": v["se"]} for k, v in g1.slopes.items()}
        )
    # the Eq. 6 increment once more with the reference's tangential springs 100x softer:
    # how much of the Eq. 6 slopes the tangential stiffness carries
    out["pred_ref_kt001"] = {}
    if eq6 is not None and mu > 0:
        try:
            g2 = predict_growth(
                frames[eq6[0]],
                [frames[eq6[1]]],
                eq6=(0, 1),
                rel_step=REL_STEP,
                params={"kt_ratio": 0.01},
            )
        except (DegenerateDataError, InputError) as e:
            out.setdefault("pred_ref_errors", []).append(f"kt001: {type(e).__name__}: {e}")
        else:
            out["pred_ref_kt001"] = {
                k: {"slope": v["slope"], "se": v["se"]} for k, v in g2.slopes.items()
            }
    where = {"jam": 0}
    if eq4 is not None and eq4[0] != 0:  # (ratio 2: the Eq. 4 reference is the jam)
        where["eq4_ref"] = eq4[0]
    if eq6 is not None:
        where["eq6_ref"] = eq6[0]
    for name, k in where.items():
        out["states"][f"{name}_dem"] = _state(frames[k], mu)
        if g is not None and name != "jam":  # the prediction starts from the jam
            out["states"][f"{name}_pred"] = _state(g.path.states[k], mu)
    return out


def _pooled(members: list, side: str, key: str):
    vals = [m[side][key] for m in members if key in m[side]]
    if len(vals) < 2:
        return None
    r = pool(
        [v["slope"] for v in vals],
        [v["se"] for v in vals],
        name=key,
        prediction=1.0,
        ci="modified-hksj",
    )
    return {
        "estimate": r.estimate,
        "ci": list(r.ci),
        "k": r.k,
        "method": r.method,
        "values": [v["slope"] for v in vals],
        "ses": [v["se"] for v in vals],
    }


def _paired(members: list, a: str, b: str, key: str):
    d = [m[a][key]["slope"] - m[b][key]["slope"] for m in members if key in m[a] and key in m[b]]
    if len(d) < 2:
        return None
    mean, ci, method = mean_interval(d)
    return {"mean": mean, "ci": list(ci), "k": len(d), "values": d, "method": method}


def _state_means(members: list) -> dict:
    out = {}
    names = []
    for m in members:
        names += [n for n in m["states"] if n not in names]
    for name in names:
        rows = [m["states"][name] for m in members if name in m["states"]]
        keys = ("z", "force_cv", "mean_mobilised", "at_limit", "mean_ft_over_fn", "n_contacts")
        s = {k: float(np.mean([r[k] for r in rows])) for k in keys}
        s["mobilised_quantiles"] = [
            float(v) for v in np.mean([r["mobilised_quantiles"] for r in rows], axis=0)
        ]
        s["k"] = len(rows)
        out[name] = s
    return out


def summarise(study: str, level: str, members: list) -> dict:
    row = {
        "study": study,
        "level": level,
        "k": len(members),
        "members": [m["member"] for m in members],
        "mu": members[0]["mu"],
        "kt_ratio": members[0]["kt_ratio"],
        "dem": {},
        "pred": {},
        "pred_ref": {},
        "pred_ref_kt001": {},
        "pred_minus_dem": {},
        "kt001_minus_ref": {},
        "prediction_errors": [m["prediction_error"] for m in members if m["prediction_error"]],
        "pred_ref_errors": [e for m in members for e in m.get("pred_ref_errors", [])],
        "eq6_excluded": [m["eq6_excluded"] for m in members if m.get("eq6_excluded")],
    }
    for key in SLOPES:
        for side in ("dem", "pred", "pred_ref", "pred_ref_kt001"):
            v = _pooled(members, side, key)
            if v is not None:
                row[side][key] = v
        v = _paired(members, "pred", "dem", key)
        if v is not None:
            row["pred_minus_dem"][key] = v
        v = _paired(members, "pred_ref_kt001", "pred_ref", key)
        if v is not None:
            row["kt001_minus_ref"][key] = v
    row["per_member"] = {
        m["member"]: {
            side: {k: v["slope"] for k, v in m[side].items()}
            for side in ("dem", "pred", "pred_ref")
        }
        for m in members
    }
    row["states"] = _state_means(members)
    ok = [m["path"] for m in members if m["path"] is not None]
    row["path"] = {
        k: int(sum(p[k] for p in ok)) for k in ("n_solves", "n_not_converged", "n_opened")
    }
    row["path"]["max_residual"] = max((p["max_residual"] for p in ok), default=None)
    row["path"]["k"] = len(ok)
    return row


# ---------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------
def _ci(v) -> str:
    if v is None:
        return "n/a"
    return f"{v['estimate']:.3g} [{v['ci'][0]:.3g}, {v['ci'][1]:.3g}]"


def _diff(v) -> str:
    if v is None:
        return "n/a"
    return f"{v['mean']:+.3g} [{v['ci'][0]:+.3g}, {v['ci'][1]:+.3g}]"


def _g(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.3g}"


def _label(row) -> str:
    return f"{row['study']}: {row['level']}"


def tables(doc: dict) -> str:
    rows = doc["levels"]
    out = [
        "| study: level | slope | k | DEM | predicted from the jam | predicted - DEM (paired) "
        "| one step from the DEM reference |",
        "|---|---|---|---|---|---|---|",
    ]
    names = {"eq4": "Eq. 4", "eq6_x": "Eq. 6 x", "eq6_y": "Eq. 6 y"}
    for row in rows:
        for key in SLOPES:
            if key not in row["dem"]:
                continue
            kp = row["pred"].get(key, {}).get("k", 0)
            out.append(
                f"| {_label(row)} | {names[key]} | {row['dem'][key]['k']}/{kp} | "
                f"{_ci(row['dem'].get(key))} | {_ci(row['pred'].get(key))} | "
                f"{_diff(row['pred_minus_dem'].get(key))} | {_ci(row['pred_ref'].get(key))} |"
            )
    out += [
        "",
        "| study: level | state | contacts | z | CV of abs(f) | mean abs(ft)/fn "
        "| m q50 | m q90 | m q99 | at the Coulomb limit |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    states = (("jam", "jam"), ("eq4_ref", "Eq. 4 ref"), ("eq6_ref", "Eq. 6 ref"))
    for row in rows:
        st = row["states"]
        for name, title in states:
            dem = st.get(f"{name}_dem")
            if dem is None:
                continue
            pred = st.get(f"{name}_pred")

            def cell(get, fmt=_g, dem=dem, pred=pred):
                a = fmt(get(dem))
                return a if pred is None else f"{a} / {fmt(get(pred))}"

            cells = [
                cell(lambda s: s["n_contacts"], lambda v: f"{v:.0f}"),
                cell(lambda s: s["z"]),
                cell(lambda s: s["force_cv"]),
                cell(lambda s: s["mean_ft_over_fn"]),
                *(cell(lambda s, i=i: s["mobilised_quantiles"][i]) for i in range(3)),
                cell(lambda s: s["at_limit"]),
            ]
            out.append(f"| {_label(row)} | {title} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def _level_of(member: str, study: str) -> str:
    # member names are <study>_<factor><value>_s<seed>, e.g. jam-ratio_jam-ratio100_s1
    body = member[len(study) + 1 :].rsplit("_s", 1)[0]
    value = body.lstrip("abcdefghijklmnopqrstuvwxyz_-")
    return f"ratio {value}" if body.startswith("jam-ratio") else body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path, help="result JSON (mechanism.json)")
    ap.add_argument(
        "--study",
        action="append",
        default=None,
        metavar="NAME=DIR",
        help="study run directories (default: the three of this section)",
    )
    ap.add_argument("--force", action="store_true", help="overwrite an existing --out")
    a = ap.parse_args(argv)
    md = a.out.with_suffix(".md")
    if a.out.suffix != ".json":
        _fail(f"--out {a.out}: expected a .json file name")
    for p in (a.out, md):
        if p.exists() and not a.force:
            _fail(f"{p} exists; pass --force to overwrite it")
    studies = STUDIES
    if a.study:
        studies = []
        for s in a.study:
            if "=" not in s:
                _fail(f"--study {s!r}: expected NAME=DIR")
            studies.append(tuple(s.split("=", 1)))
    levels = []
    for study, directory in studies:
        mdir = Path(directory) / "members"
        run = Path(directory) / "run.json"
        if run.exists():  # the study's own finished members (not leftovers of an edit)
            try:
                names = [
                    m["name"]
                    for m in json.loads(run.read_text())["members"]
                    if m.get("status") in ("done", "skipped")
                ]
            except (OSError, ValueError, KeyError, TypeError) as e:
                _fail(
                    f"{run}: cannot read its members ({e}); expected the run.json "
                    "that 'forcenet study run' writes"
                )
            gsds = sorted(mdir / f"{n}.gsd" for n in names)
        else:
            gsds = sorted(mdir.glob(f"{study}_*.gsd"))
        if not gsds:
            _fail(
                f"{mdir}: no member trajectories {study}_*.gsd; run "
                f"'forcenet study run examples/studies/{study}.toml --out {directory}' first"
            )
        by_level: dict[str, list] = {}
        for gsd in gsds:
            tj = gsd.with_suffix(".tests.json")
            if not tj.exists():
                _fail(f"{tj} is missing: the member {gsd.name} has no test results")
            print(f"{gsd.name} ...", end=" ", flush=True)
            m = analyse_member(gsd, tj, eq6_used=study not in EQ4_ONLY)
            print(f"{m['seconds']:.1f} s", flush=True)
            by_level.setdefault(_level_of(gsd.stem, study), []).append(m)

        def order(lv):
            try:
                return float(lv.split(" ", 1)[-1])
            except ValueError:
                return math.inf

        for lv in sorted(by_level, key=order):
            levels.append(summarise(study, lv, by_level[lv]))
    # each control level against the same level of the first study, paired by seed
    # (same discs and the same frictionless jam at 1 kN/m: the seeds share their gas)
    base = {r["level"]: r for r in levels if r["study"] == studies[0][0]}
    controls = []
    for r in levels:
        b = base.get(r["level"])
        if r["study"] == studies[0][0] or b is None:
            continue
        seed = {m.rsplit("_s", 1)[1]: m for m in b["per_member"]}
        for key in SLOPES:
            d = [
                v["dem"][key] - b["per_member"][seed[m.rsplit("_s", 1)[1]]]["dem"][key]
                for m, v in r["per_member"].items()
                if key in v["dem"]
                and m.rsplit("_s", 1)[1] in seed
                and key in b["per_member"][seed[m.rsplit("_s", 1)[1]]]["dem"]
            ]
            if len(d) >= 2:
                mean, ci, method = mean_interval(d)
                controls.append(
                    {
                        "study": r["study"],
                        "level": r["level"],
                        "slope": key,
                        "versus": b["study"],
                        "mean": mean,
                        "ci": list(ci),
                        "k": len(d),
                        "values": d,
                        "method": method,
                    }
                )
    doc = {
        "command": "python examples/mechanism.py --out docs/data/mechanism.json",
        "studies": {s: d for s, d in studies},
        "rel_step": REL_STEP,
        "quantiles": list(QUANTILES),
        "interval": "slopes: random effects over seeds (Paule-Mandel tau^2, modified HKSJ), "
        "each member's HC3 standard error; paired differences: t interval of "
        "the per-seed differences on k - 1 dof; states: means over seeds",
        "levels": levels,
        "control_minus_base": controls,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(a.out) as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    with atomic_open(md) as fh:
        fh.write(tables(doc))
    print(f"wrote {a.out} and {md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
