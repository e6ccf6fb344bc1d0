"""forcenet DEM against LAMMPS and YADE on the same packing, alternating runs.

Usage::

    python benchmarks/bench_vs_codes.py --json benchmarks/results/bench_vs_codes.json
    python benchmarks/bench_vs_codes.py --json ... --co-load --repeat 5

One packing for every code: the last frame of ``data/quick-hydrostatic.gsd``
(N = 1000, p = 1000 N/m) tiled 5 x 1 (N = 5000; the tiling ``bench_engine.py``
uses), all velocities, spins and tangential springs zero. The cell is fixed (no
servo, zero velocity gradient); every code runs ``--settle`` steps (500) and then
``--steps`` timed steps (5000) with the same time step (forcenet's
``0.3 sqrt(min m / max kn)``), the same masses (spheres of density 2650 kg/m^3:
``4/3 pi r^3 rho``, ``2/5 m r^2``) and, as far as each code allows, the same law:

- forcenet ``sims.dem``: ``kn = E 2 ri rj / (ri + rj)`` per pair, ``kt = kn``,
  Coulomb ``mu = 0.5``, Cundall local damping 0.7, Verlet skin ``0.15 rmin``.
- YADE (``yade -j1``): the identical law (``FrictMat`` with ``poisson = kt/kn = 1``,
  ``Ip2_FrictMat_FrictMat_FrictPhys``, ``Law2_ScGeom_FrictPhys_CundallStrack``,
  ``NewtonIntegrator(damping=0.7)``), spheres in the plane z = 0 with the z
  translation and x, y rotations blocked, periodic cell with the same tilt,
  ``verletDist`` = half the skin (the same pair cutoff and rebuild criterion).
- LAMMPS (``lmp``, one MPI rank, ``dimension 2``, triclinic cell): ``pair_style
  gran/hooke/history`` has one constant ``kn`` (the mean of forcenet's per-pair
  values over the contacts at the start), ``kt = kn``, no contact damping, and no
  local (Cundall) damping in this LAMMPS (2021), so ``fix viscous`` with the
  damping ratio ``0.7 / pi`` (Cundall's equivalence ``alpha = pi zeta``) of a mean
  contact stands in for it; ``neighbor`` skin as forcenet's, checked every step.
  The row ``lammps-undamped`` drops ``fix viscous`` (less work than the others).

Each code runs in its own process; the timed window is measured inside it (forcenet
and YADE: ``time.process_time`` / ``perf_counter`` around the run; LAMMPS: its
"Loop time" and "% CPU use" of the timed run). The parent records the load average
before and after every run and the child's total CPU time from ``getrusage``. Runs
alternate code by code, ``--repeat`` times; medians are reported, and the ratios
both as ratios of medians and as medians of the per-round ratios. ``--co-load``
runs one extra CPU-bound process during the measurements; quiet and co-loaded
results are kept in separate sections of the same JSON (``quiet``, ``co_loaded``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

TARGETS = {"lammps": 2.0, "yade": 15.0}  # forcenet 1 thread, per CPU-second


# -- the packing ---------------------------------------------------------------------------
def build_packing(path: Path) -> dict:
    """Tile the packing, compute the law's constants, save everything every code reads."""
    from bench_engine import tiled_packing

    from sims.dem.engine import DEMEngine

    pos, radii, box, p = tiled_packing(5, 1)
    eng = DEMEngine(pos, radii, box)
    prm = eng.params
    snap = eng.snapshot()
    c = snap.contacts
    ri, rj = radii[c.i], radii[c.j]
    kn = prm.E * 2.0 * ri * rj / (ri + rj)
    mass = prm.density * 4.0 / 3.0 * np.pi * radii**3
    zeta = prm.damping / math.pi
    gamma = 2.0 * zeta * math.sqrt(float(kn.mean()) * float(mass.mean()))
    info = {
        "n": int(len(radii)),
        "contacts_initial": int(len(c)),
        "coordination_initial": 2.0 * len(c) / len(radii),
        "pressure_of_frame": float(p),
        "Lx": box.Lx,
        "Ly": box.Ly,
        "h01": float(box.matrix[0, 1]),
        "dt": eng.dt0,
        "E": prm.E,
        "kt_ratio": prm.kt_ratio,
        "mu": prm.mu,
        "density": prm.density,
        "damping": prm.damping,
        "skin": prm.skin * float(radii.min()),
        "rmin": float(radii.min()),
        "rmax": float(radii.max()),
        "kn_mean": float(kn.mean()),
        "kn_sd_relative": float(kn.std() / kn.mean()),
        "lammps_viscous_gamma": gamma,
    }
    np.savez(path, positions=box.wrap(pos), radii=radii, **{k: v for k, v in info.items()})
    return info


# -- forcenet child -------------------------------------------------------------------------
def child_forcenet(packing: Path, threads: int, settle: int, steps: int, fixed=False) -> dict:
    from forcenet.core.box import Box
    from sims.base import StressTarget
    from sims.dem.engine import DEMEngine

    d = np.load(packing)
    box = Box(float(d["Lx"]), float(d["Ly"]), float(d["h01"]) / float(d["Ly"]))
    eng = DEMEngine(d["positions"], d["radii"], box, threads=threads)
    eng.set_target(StressTarget(None, None, None))  # fixed cell
    if fixed:  # the thread policy always keeps all threads (as before it existed)
        eng.thread_policy.margin = 0.0
    builds = [0]
    rebuild = eng._rebuild

    def counting():
        builds[0] += 1
        rebuild()

    eng._rebuild = counting
    eng.run(settle)
    c0 = eng.diagnostics()["contacts"]
    b0 = builds[0]
    t0, p0 = time.perf_counter(), time.process_time()
    eng.run(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - p0
    return {
        "wall": wall,
        "cpu": cpu,
        "contacts_start": c0,
        "contacts_end": eng.diagnostics()["contacts"],
        "rebuilds": builds[0] - b0,
        "thread_blocks": [list(b) for b in eng.thread_policy.history],
    }


# -- LAMMPS ---------------------------------------------------------------------------------
def write_lammps(work: Path, d, *, viscous: bool) -> Path:
    n = int(d["n"])
    Lx, Ly, h01 = float(d["Lx"]), float(d["Ly"]), float(d["h01"])
    xlo, ylo = -(Lx + h01) / 2, -Ly / 2  # origin -(a + b)/2: forcenet's s in [-1/2, 1/2)
    zh = 2.0 * float(d["rmax"])
    lines = [
        "forcenet bench_vs_codes packing (2D, spheres of density rho)",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        f"{xlo!r} {xlo + Lx!r} xlo xhi",
        f"{ylo!r} {ylo + Ly!r} ylo yhi",
        f"{-zh!r} {zh!r} zlo zhi",
        f"{h01!r} 0.0 0.0 xy xz yz",
        "",
        "Atoms # sphere",
        "",
    ]
    rho = float(d["density"])
    for k, ((x, y), r) in enumerate(zip(d["positions"].tolist(), d["radii"].tolist()), start=1):
        lines.append(f"{k} 1 {2 * r!r} {rho!r} {x!r} {y!r} 0.0")
    (work / "packing.data").write_text("\n".join(lines) + "\n")
    kn = float(d["kn_mean"])
    kt = kn * float(d["kt_ratio"])
    damp = f"fix damp all viscous {float(d['lammps_viscous_gamma'])!r}" if viscous else ""
    script = f"""
units si
dimension 2
boundary p p p
atom_style sphere
comm_modify vel yes
read_data packing.data
pair_style gran/hooke/history {kn!r} {kt!r} 0.0 0.0 {float(d["mu"])!r} 0
pair_coeff * *
neighbor {float(d["skin"])!r} bin
neigh_modify delay 0 every 1 check yes
timestep {float(d["dt"])!r}
fix integ all nve/sphere
fix flat all enforce2d
{damp}
compute cc all contact/atom
compute nc all reduce sum c_cc
variable contacts equal c_nc/2
thermo_style custom step v_contacts
thermo 1000000
run {int(d["settle"])}
run {int(d["steps"])}
"""
    (work / "in.bench").write_text(script)
    return work / "in.bench"


def parse_lammps(log: str, n_steps: int) -> dict:
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", log)
    cpu_use = re.findall(r"([0-9.]+)% CPU use", log)
    builds = re.findall(r"Neighbor list builds = (\d+)", log)
    dangerous = re.findall(r"Dangerous builds = (\d+)", log)
    if not loops or int(loops[-1][1]) != n_steps:
        raise RuntimeError("LAMMPS log has no timed run of the expected length")
    # thermo tables: 'Step v_contacts' header then rows; the last run's first/last rows
    tables = re.findall(r"Step\s+v_contacts\s*\n((?:\s*\d+\s+[0-9.eE+-]+\s*\n)+)", log)
    rows = [ln.split() for ln in tables[-1].strip().splitlines()]
    wall = float(loops[-1][0])
    return {
        "wall": wall,
        "cpu": wall * float(cpu_use[-1]) / 100.0,
        "cpu_use_percent": float(cpu_use[-1]),
        "contacts_start": int(float(rows[0][1])),
        "contacts_end": int(float(rows[-1][1])),
        "rebuilds": int(builds[-1]),
        "dangerous_builds": int(dangerous[-1]),
    }


# -- YADE -----------------------------------------------------------------------------------
YADE_SCRIPT = r"""
import json, math, os, time
import numpy as np
d = np.load(os.environ["BENCH_PACKING"])
O.periodic = True
Lx, Ly, h01, rmax = float(d["Lx"]), float(d["Ly"]), float(d["h01"]), float(d["rmax"])
O.cell.hSize = Matrix3(Lx, h01, 0, 0, Ly, 0, 0, 0, 8 * rmax)
mat = O.materials.append(FrictMat(young=float(d["E"]), poisson=float(d["kt_ratio"]),
                                  frictionAngle=math.atan(float(d["mu"])),
                                  density=float(d["density"])))
for (x, y), r in zip(d["positions"], d["radii"]):
    b = sphere((float(x), float(y), 0.0), float(r), material=mat)
    b.state.blockedDOFs = "zXY"
    O.bodies.append(b)
collider = InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.5 * float(d["skin"]))
O.engines = [
    ForceResetter(),
    collider,
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=float(d["damping"]), gravity=(0, 0, 0)),
]
O.dt = float(d["dt"])
def contacts():
    return sum(1 for i in O.interactions if i.isReal and i.geom.penetrationDepth > 0)
O.run(int(os.environ["BENCH_SETTLE"]), True)
c0, a0 = contacts(), collider.numAction
t0, p0 = time.perf_counter(), time.process_time()
O.run(int(os.environ["BENCH_STEPS"]), True)
wall, cpu = time.perf_counter() - t0, time.process_time() - p0
out = {"wall": wall, "cpu": cpu, "contacts_start": c0, "contacts_end": contacts(),
       "rebuilds": collider.numAction - a0}
open(os.environ["BENCH_OUT"], "w").write(json.dumps(out))
"""


# -- running --------------------------------------------------------------------------------
def _env():
    env = dict(os.environ)
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def run_one(code: str, work: Path, packing: Path, d, args) -> dict:
    """One run of ``code`` in a child process; the timed window measured inside it."""
    out = work / f"out-{code}.json"
    out.unlink(missing_ok=True)
    env = _env()
    if code.startswith("forcenet"):
        threads = int(code.split("-t")[1].split("-")[0])
        env["OMP_NUM_THREADS"] = str(threads)
        spec = f"{threads}fixed" if code.endswith("-fixed") else str(threads)
        cmd = [sys.executable, __file__, "--child", str(packing), spec, str(out)]
        cmd += ["--settle", str(args.settle), "--steps", str(args.steps)]
        cwd = ROOT
    elif code.startswith("lammps"):
        inp = write_lammps(work, d, viscous=(code == "lammps"))
        cmd = ["lmp", "-in", inp.name, "-log", "log.lammps", "-screen", "none", "-nocite"]
        cwd = work
    else:
        (work / "bench_yade.py").write_text(YADE_SCRIPT)
        env.update(BENCH_PACKING=str(packing), BENCH_OUT=str(out))
        env.update(BENCH_SETTLE=str(args.settle), BENCH_STEPS=str(args.steps))
        cmd = ["yade", "-n", "-x", "-j1", "bench_yade.py"]
        cwd = work
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    la0 = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    total_wall = time.perf_counter() - t0
    la1 = os.getloadavg()
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{code} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    if code.startswith("lammps"):
        res = parse_lammps((work / "log.lammps").read_text(), args.steps)
    else:
        res = json.loads(out.read_text())
    n = int(d["n"])
    res.update(
        code=code,
        per_cpu_second=n * args.steps / res["cpu"],
        per_wall_second=n * args.steps / res["wall"],
        load_average_before=list(la0),
        load_average_after=list(la1),
        process_cpu_seconds=(ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime),
        process_wall_seconds=total_wall,
    )
    return res


def available(codes):
    have, notes = [], {}
    for c in codes:
        exe = "lmp" if c.startswith("lammps") else ("yade" if c == "yade" else None)
        if exe is None or shutil.which(exe):
            have.append(c)
        else:
            notes[c] = f"skipped: `{exe}` not found on PATH"
    return have, notes


def summarise(runs, codes, repeat):
    med = {}
    for c in codes:
        rs = [r for r in runs if r["code"] == c]
        med[c] = {
            "per_cpu_second": statistics.median(r["per_cpu_second"] for r in rs),
            "per_wall_second": statistics.median(r["per_wall_second"] for r in rs),
            "cpu_seconds": statistics.median(r["cpu"] for r in rs),
            "wall_seconds": statistics.median(r["wall"] for r in rs),
            "contacts_start": [r["contacts_start"] for r in rs],
            "contacts_end": [r["contacts_end"] for r in rs],
            "rebuilds": [r["rebuilds"] for r in rs],
            "load_average_1min": [r["load_average_before"][0] for r in rs],
            "runs": len(rs),
        }
    ratios = {}
    ref = "forcenet-t1"
    for c in codes:
        if c.startswith("forcenet") or ref not in med:
            continue
        per_round = []
        for k in range(repeat):
            a = [r for r in runs if r["code"] == ref and r["round"] == k]
            b = [r for r in runs if r["code"] == c and r["round"] == k]
            if a and b:
                per_round.append(
                    {
                        "per_cpu_second": a[0]["per_cpu_second"] / b[0]["per_cpu_second"],
                        "per_wall_second": a[0]["per_wall_second"] / b[0]["per_wall_second"],
                    }
                )
        ratios[f"{ref}/{c}"] = {
            "per_cpu_second_ratio_of_medians": med[ref]["per_cpu_second"]
            / med[c]["per_cpu_second"],
            "per_wall_second_ratio_of_medians": med[ref]["per_wall_second"]
            / med[c]["per_wall_second"],
            "per_cpu_second_median_of_round_ratios": statistics.median(
                x["per_cpu_second"] for x in per_round
            ),
            "per_wall_second_median_of_round_ratios": statistics.median(
                x["per_wall_second"] for x in per_round
            ),
            "per_cpu_second_round_ratios": [x["per_cpu_second"] for x in per_round],
        }
    for two in ("forcenet-t2", "forcenet-t2-fixed"):
        if two in med and ref in med:
            per_round = []
            for k in range(repeat):
                a = [r for r in runs if r["code"] == two and r["round"] == k]
                b = [r for r in runs if r["code"] == ref and r["round"] == k]
                if a and b:
                    per_round.append(a[0]["per_wall_second"] / b[0]["per_wall_second"])
            ratios[f"{two}/forcenet-t1 (per wall-s)"] = {
                "ratio_of_medians": med[two]["per_wall_second"] / med[ref]["per_wall_second"],
                "median_of_round_ratios": statistics.median(per_round) if per_round else None,
                "round_ratios": per_round,
            }
    targets = {}
    for c, goal in TARGETS.items():
        key = f"{ref}/{c}"
        if key in ratios:
            got = ratios[key]["per_cpu_second_ratio_of_medians"]
            targets[c] = {
                "target": goal,
                "measured": got,
                "reached": got >= goal,
                "fraction_of_target": got / goal,
            }
    return med, ratios, targets


DIFFERENCES = {
    "lammps": (
        "one constant kn (the mean of forcenet's per-pair kn, relative sd in packing."
        "kn_sd_relative) instead of kn = E 2 ri rj/(ri+rj) per pair; no Cundall local "
        "damping in LAMMPS 2021: fix viscous (an extra pass over the atoms, a different "
        "dissipation) stands in; velocity-Verlet instead of leapfrog; tangential "
        "history rotated onto the tangent plane each step (forcenet keeps a scalar); "
        "LAMMPS sorts atoms spatially every 1000 steps, forcenet at every rebuild"
    ),
    "lammps-undamped": (
        "as lammps, without fix viscous (no damping at all: less work per step than "
        "forcenet and YADE, and the packing does not settle in the same way)"
    ),
    "yade": (
        "identical law, damping and time step; YADE is a 3D code (spheres in the plane "
        "with DOFs blocked: 3D vectors, quaternions, generic functor dispatch), pair "
        "candidates from a sweep-and-prune collider instead of a cell list"
    ),
    "forcenet": (
        "fixed cell: the affine-stiffness sums of the servo are skipped (as for any "
        "strain-controlled run), the stress sums are still taken every step; "
        "forcenet-t2 lets the thread policy pick 1 or 2 threads per block, "
        "forcenet-t2-fixed keeps 2 threads throughout"
    ),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="output JSON file (quiet/co_loaded sections merged)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--settle", type=int, default=500)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument(
        "--codes",
        nargs="*",
        default=["forcenet-t1", "lammps", "yade", "forcenet-t2", "lammps-undamped"],
    )
    ap.add_argument("--co-load", action="store_true", help="one extra CPU-bound process")
    ap.add_argument("--note", default="", help="free text stored with the section")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        packing, threads, out = args.child
        fixed = threads.endswith("fixed")
        res = child_forcenet(
            Path(packing), int(threads.removesuffix("fixed")), args.settle, args.steps, fixed
        )
        Path(out).write_text(json.dumps(res))
        return
    if not args.json:
        ap.error("--json is required")
    codes, notes = available(args.codes)
    hog = None
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        packing = work / "packing.npz"
        info = build_packing(packing)
        d = dict(np.load(packing))
        d.update(settle=args.settle, steps=args.steps)
        if args.co_load:
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            time.sleep(2.0)
        runs = []
        try:
            for k in range(args.repeat):
                for c in codes:
                    r = run_one(c, work, packing, d, args)
                    r["round"] = k
                    runs.append(r)
                    print(
                        f"round {k} {c}: {r['per_cpu_second']:.3g}/CPU-s "
                        f"{r['per_wall_second']:.3g}/wall-s contacts "
                        f"{r['contacts_start']}->{r['contacts_end']} rebuilds {r['rebuilds']} "
                        f"load {r['load_average_before'][0]:.2f}",
                        flush=True,
                    )
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
    med, ratios, targets = summarise(runs, codes, args.repeat)
    section = {
        "co_load": bool(args.co_load),
        "co_load_process": "python -c 'while True: pass' (one CPU-bound process)"
        if args.co_load
        else None,
        "repeat": args.repeat,
        "medians": med,
        "ratios": ratios,
        "targets": targets,
        "runs": runs,
        "skipped": notes,
        "load_average_1min_range": [
            min(r["load_average_before"][0] for r in runs),
            max(r["load_average_after"][0] for r in runs),
        ],
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "note": args.note,
        "forcenet_source": _forcenet_source(),
        # also per section: the other section, kept from an older run, keeps its own CPU
        "cpu": machine_info(),
    }
    path = Path(args.json)
    old = json.loads(path.read_text()) if path.exists() else {}
    out = {
        "benchmark": "bench_vs_codes",
        "packing": info,
        "settle_steps": args.settle,
        "timed_steps": args.steps,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "affinity": len(os.sched_getaffinity(0)),
            "processor": platform.processor(),
        },
        "cpu": section["cpu"],
        "versions": _versions(),
        "what_still_differs": DIFFERENCES,
        "units": {
            "per_cpu_second": "particle-steps per CPU second of the code's process, timed "
            "window only (all threads)",
            "per_wall_second": "particle-steps per wall-clock second, timed window only",
            "ratio": "forcenet 1 thread / code (> 1: forcenet faster)",
        },
    }
    for key in ("quiet", "co_loaded"):
        if key in old:
            out[key] = old[key]
    out["co_loaded" if args.co_load else "quiet"] = section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    for key, v in ratios.items():
        print(key, round(v.get("per_cpu_second_ratio_of_medians", v.get("ratio_of_medians")), 3))


def _forcenet_source() -> dict:
    """Which forcenet engine was measured: the git commit (if any) and a hash of the
    sources of ``sims/dem`` (the code that runs in the timed window)."""
    import hashlib

    h = hashlib.sha256()
    for f in sorted((ROOT / "sims" / "dem").rglob("*.py")):
        h.update(f.relative_to(ROOT).as_posix().encode())
        h.update(f.read_bytes())
    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        commit = ""
    return {"commit": commit or None, "sims_dem_sha256": h.hexdigest()[:16]}


def _versions():
    import numba

    v = {"python": platform.python_version(), "numba": numba.__version__}
    if shutil.which("lmp"):
        head = subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout
        m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", head)
        v["lammps"] = m.group(1).strip() if m else "unknown"
    if shutil.which("yade"):
        out = subprocess.run(["yade", "--version"], capture_output=True, text=True).stdout
        m = re.search(r"Yade version: (\S+)", out)
        v["yade"] = m.group(1) if m else "unknown"
    return v


if __name__ == "__main__":
    main()
