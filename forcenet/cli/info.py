"""``forcenet info FILE``: what a trajectory holds, frame by frame."""

from __future__ import annotations

import sys

from forcenet.cli._common import add_force, add_json, check_outputs, to_stdout, write_json


def register(subparsers) -> None:
    """Add the ``info`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``info``, whose ``func`` default
        is :func:`run`.
    """
    p = subparsers.add_parser(
        "info",
        help="summarise a trajectory: frames, particles, contacts, stresses, schema",
        description="Read every frame of a forcenet GSD trajectory (verifying checksums) "
        "and print the schema version, the engine/metadata of the first frame and one line "
        "per frame: step, time, N, contacts M, coordination z = 2M/N, pressure p and the "
        "stress components (N/m, compression positive).",
    )
    p.add_argument("file", nargs="?", help="trajectory file (.gsd)")
    add_json(p, "the summary (every frame's row)")
    p.add_argument(
        "--max-rows",
        type=int,
        default=40,
        metavar="K",
        help="print at most K frame rows (first and last halves; default 40, 0 = all)",
    )
    add_force(p)
    p.set_defaults(func=run, json_positional="file")


def _frame_row(k: int, s) -> dict:
    st = s.stress
    return {
        "frame": k,
        "step": s.step,
        "time": s.time,
        "N": s.n_particles,
        "contacts": len(s.contacts),
        "z": s.coordination(),
        "p": s.pressure,
        "sigma_xx": float(st[0, 0]),
        "sigma_yy": float(st[1, 1]),
        "sigma_xy": float(0.5 * (st[0, 1] + st[1, 0])),
        "q_over_p": s.deviator_ratio if s.pressure > 0 else float("nan"),
        "porosity": s.porosity,
        "unbalanced_ratio": s.diagnostics.get("unbalanced_ratio"),
        "target_p": None
        if s.target_stress is None
        else float(0.5 * (s.target_stress[0, 0] + s.target_stress[1, 1])),
    }


def summarise(path) -> dict:
    """Everything ``forcenet info`` prints, as a JSON-ready dict.

    Parameters
    ----------
    path : str or os.PathLike
        The forcenet trajectory (GSD file).

    Returns
    -------
    dict
        ``file``, ``schema`` (name, version, writer), ``frames``,
        ``incomplete_frames``, ``metadata``, ``box`` (of the first frame) and ``rows``
        (one per frame: step, time, N, contacts, z, pressure p and stress
        components in N/m).
    """
    from forcenet.io.gsd import Trajectory

    with Trajectory(path) as t:
        rows, box = [], None
        for k, s in enumerate(t):
            rows.append(_frame_row(k, s))
            box = s.box.to_dict() if box is None else box
        meta = dict(t.metadata)
    return {
        "file": str(path),
        "schema": {"name": "forcenet", "version": list(t.schema_version), "writer": t.writer},
        "frames": len(rows),
        "incomplete_frames": t.incomplete_frames,
        "metadata": meta,
        "box": box,
        "rows": rows,
    }


def _fmt(v, width=11):
    if v is None:
        return f"{'-':>{width}}"
    if isinstance(v, int):
        return f"{v:>{width}d}"
    return f"{v:>{width}.5g}"


def run(args) -> int:
    """Run ``forcenet info`` on parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The options of the parser :func:`register` defines.

    Returns
    -------
    int
        The exit status, 0 on success (:func:`forcenet.cli.main` turns errors into 2).

    Raises
    ------
    forcenet.errors.InputError
        When an option value is out of its range (one line naming the option).
    """
    from forcenet._json import default as _json_default
    from forcenet.errors import InputError

    if args.max_rows < 0:
        raise InputError(f"--max-rows must be >= 0, got {args.max_rows}")
    check_outputs(args, [args.file], "json")  # --json PATH: refused before reading
    info = summarise(args.file)
    out = sys.stdout
    if args.json:
        write_json(args.json, info, default=_json_default, indent=1)
        if to_stdout(args.json):
            return 0
    meta = info["metadata"]
    v = ".".join(map(str, info["schema"]["version"]))
    print(f"file:    {info['file']}", file=out)
    print(f"schema:  forcenet {v} (written by {info['schema']['writer']})", file=out)
    print(
        f"frames:  {info['frames']}"
        + (
            f" (+{info['incomplete_frames']} incomplete, skipped)"
            if info["incomplete_frames"]
            else ""
        ),
        file=out,
    )
    if meta:
        engine = meta.get("engine", "?")
        seed = meta.get("seed")
        print(f"engine:  {engine}" + ("" if seed is None else f", seed {seed}"), file=out)
        params = meta.get("params")
        if isinstance(params, dict) and params:
            text = ", ".join(f"{k}={params[k]!r}" for k in list(params)[:12])
            more = len(params) - 12
            print(f"params:  {text}" + (f", ... (+{more})" if more > 0 else ""), file=out)
        others = [k for k in meta if k not in ("engine", "seed", "params")]
        if others:
            print(f"metadata: {', '.join(others)}", file=out)
    rows = info["rows"]
    if not rows:
        return 0
    b = info["box"]
    kinds = "/".join("periodic" if p else "walls" for p in b["periodic"])
    print(
        f"box:     Lx={b['Lx']:.6g} m, Ly={b['Ly']:.6g} m, xy={b['xy']:.6g}, x/y {kinds} "
        f"(frame 0); porosity {rows[0]['porosity']:.4f}",
        file=out,
    )
    cols = [
        "frame",
        "step",
        "time",
        "N",
        "contacts",
        "z",
        "p",
        "sigma_xx",
        "sigma_yy",
        "sigma_xy",
        "q_over_p",
        "target_p",
    ]
    if any(r["unbalanced_ratio"] is not None for r in rows):
        cols.append("unbalanced_ratio")
    widths = {"frame": 6, "N": 7, "contacts": 9, "z": 7, "unbalanced_ratio": 17}
    print("".join(f"{c:>{widths.get(c, 11)}}" for c in cols), file=out)
    shown = rows
    if args.max_rows and len(rows) > args.max_rows:
        half = args.max_rows // 2
        shown = rows[:half] + [None] + rows[-(args.max_rows - half) :]
    for r in shown:
        if r is None:
            print(f"{'...':>6}  ({len(rows) - args.max_rows} frames not shown)", file=out)
            continue
        print("".join(_fmt(r[c], widths.get(c, 11)) for c in cols), file=out)
    print(
        "units: time s, p and sigma N/m (compression positive), z = 2M/N, "
        "target_p = mean of the target stress",
        file=out,
    )
    return 0
