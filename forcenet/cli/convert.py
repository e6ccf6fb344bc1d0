"""``forcenet convert OUT.gsd --lammps ATOMS PAIRS | --csv DIR... | --from yade|pegs FILE...``:
other codes' data to GSD."""

from __future__ import annotations

import os

import numpy as np

from forcenet._safeio import OutputLock, check_output


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert",
        help="turn LAMMPS granular dumps or CSV frames into a forcenet trajectory",
        description="Read LAMMPS granular output (a `dump custom` atom file and a `dump "
        "local` pair file, see forcenet.io.lammps) or CSV frame directories (the layout of "
        "`forcenet export --csv`) and write them as one forcenet GSD trajectory, which every "
        "other command reads. OUT is written completely or not at all.",
    )
    _add_sources(p)
    _add_reading_options(p)
    _add_unit_options(p)
    _add_frame_options(p)
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run)


def _add_sources(p) -> None:
    """OUT and the input files, one of --lammps, --csv, --from."""
    p.add_argument("out", metavar="OUT.gsd", help="trajectory file to write")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--lammps",
        nargs=2,
        metavar=("ATOMS", "PAIRS"),
        help="LAMMPS atom dump and pair (dump local) file",
    )
    src.add_argument(
        "--csv",
        nargs="+",
        metavar="DIR",
        help="CSV frame directories, one frame each, in this order",
    )
    src.add_argument(
        "--from",
        dest="from_",
        nargs="+",
        metavar=("FORMAT", "FILE"),
        help="'yade SPHERES.vtk INTRS.vtk CELL.vtk [...]' (yade.export.VTKExporter files, "
        "one state per triple, see forcenet.io.yade) or 'pegs SOLVED.mat [...]' (PeGS "
        "solver output, one image each, see forcenet.io.pegs)",
    )


def _add_reading_options(p) -> None:
    """--param and --pair-columns: what the input files hold besides the arrays."""
    p.add_argument(
        "--param",
        action="append",
        metavar="KEY=VALUE",
        help="contact-law parameter stored with --from frames (E in Pa, kt_ratio, mu), "
        "read by forcenet.stiffness and `forcenet simulate --from` (repeatable)",
    )
    p.add_argument(
        "--pair-columns",
        metavar="ROLES",
        help="comma-separated role of every pair-dump column (id1,id2,force,fx,"
        "fy,ftx,fty; other names are ignored); default: the documented layout "
        "'index,id1,id2,force,fx,fy,ftx,fty' or the header's own names",
    )


def _add_unit_options(p) -> None:
    """The input's length, force and time units and the LAMMPS time step."""
    p.add_argument(
        "--length-scale",
        type=float,
        default=None,
        metavar="F",
        help="length unit in m (LAMMPS, YADE: default 1, SI; PeGS: metres per pixel, "
        "default from the discs' rm / r)",
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="LAMMPS force unit in N (default 1)",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="LAMMPS time unit in s (default 1)",
    )
    p.add_argument(
        "--timestep",
        type=float,
        default=None,
        metavar="DT",
        help="LAMMPS time step, to compute times from step counts",
    )


def _add_frame_options(p) -> None:
    """Per-frame policies: attractive pairs, sliding flags, the CSV box, unmatched steps."""
    p.add_argument(
        "--attractive",
        choices=("error", "drop", "clip"),
        default="error",
        help="pairs with a negative normal force: fail (default), drop, or fn = 0",
    )
    p.add_argument(
        "--friction",
        type=float,
        default=None,
        metavar="MU",
        help="flag contacts with |ft| >= MU fn as sliding",
    )
    p.add_argument(
        "--box",
        type=float,
        nargs="+",
        metavar="L",
        help="Lx Ly [xy] for CSV directories without frame.json",
    )
    p.add_argument(
        "--unmatched-steps",
        choices=("error", "drop"),
        default="error",
        help="LAMMPS time steps in only one of the two dumps: fail naming them (default) "
        "or keep the common steps with a warning",
    )


def run(args) -> int:
    from forcenet.errors import InputError
    from forcenet.io.csv import read_csv
    from forcenet.io.gsd import write_trajectory
    from forcenet.io.lammps import read_lammps

    inputs = [*(args.lammps or []), *(getattr(args, "from_", None) or [])[1:]]
    for d in args.csv or []:
        inputs += [os.path.join(d, n) for n in ("particles.csv", "contacts.csv", "frame.json")]
    check_output(args.out, inputs=inputs, force=args.force, option="OUT")
    if args.box is not None and len(args.box) not in (2, 3):
        raise InputError(f"--box takes Lx Ly [xy], got {len(args.box)} value(s)")
    if args.lammps:
        roles = None
        if args.pair_columns:
            roles = tuple(r.strip() for r in args.pair_columns.split(","))
        snaps = read_lammps(
            *args.lammps,
            pair_columns=roles,
            length_scale=1.0 if args.length_scale is None else args.length_scale,
            force_scale=args.force_scale,
            time_scale=args.time_scale,
            timestep=args.timestep,
            attractive=args.attractive,
            friction=args.friction,
            unmatched=args.unmatched_steps,
        )
    elif args.from_:
        snaps = _read_from(args)
    else:
        if args.box is not None and len(args.box) not in (2, 3):
            raise InputError(f"--box takes Lx Ly [xy], got {len(args.box)} value(s)")
        snaps = [read_csv(d, box=args.box) for d in args.csv]
    for k, s in enumerate(snaps):  # a box smaller than the particles: porosity < 0
        solid = float(np.pi * np.sum(s.radii**2))
        if solid > s.box.area:
            given = f"--box {' '.join(map(str, args.box))}" if args.box else "the box"
            raise InputError(
                f"{given} of frame {k} ({s.box.Lx:.6g} x {s.box.Ly:.6g} m) is smaller than the "
                f"particles' total area {solid:.6g} m^2 (porosity {1 - solid / s.box.area:.5g})"
            )
    with OutputLock(args.out):
        write_trajectory(args.out, snaps)
    n = sorted({s.n_particles for s in snaps})
    m = [len(s.contacts) for s in snaps]
    print(
        f"wrote {len(snaps)} frame(s) to {args.out}: N={n[0] if len(n) == 1 else n}, "
        f"contacts {min(m)}..{max(m)}"
    )
    return 0


def _read_from(args) -> list:
    """Frames of ``--from FORMAT FILE...`` (YADE VTK triples or PeGS .mat files)."""
    from forcenet.errors import InputError

    fmt, files = args.from_[0].lower(), args.from_[1:]
    params = {}
    for item in args.param or []:
        key, sep, val = item.partition("=")
        try:
            params[key.strip()] = float(val)
        except ValueError:
            raise InputError(f"--param expects KEY=NUMBER, got {item!r}") from None
        if not sep or not key.strip():
            raise InputError(f"--param expects KEY=NUMBER, got {item!r}")
    if fmt == "yade":
        from forcenet.io.yade import read_yade

        if not files or len(files) % 3:
            raise InputError(
                f"--from yade takes SPHERES INTRS CELL per state (VTKExporter files), got "
                f"{len(files)} file(s)"
            )
        return [
            read_yade(
                *files[k : k + 3],
                length_scale=1.0 if args.length_scale is None else args.length_scale,
                force_scale=args.force_scale,
                time_scale=args.time_scale,
                friction=args.friction,
                params=params or None,
                step=k // 3,
            )
            for k in range(0, len(files), 3)
        ]
    if fmt == "pegs":
        from forcenet.io.pegs import read_pegs

        if not files:
            raise InputError("--from pegs takes one or more PeGS *_solved.mat files")
        return [
            read_pegs(f, length_scale=args.length_scale, params=params or None, step=k)
            for k, f in enumerate(files)
        ]
    raise InputError(f"--from: unknown format {fmt!r}; expected 'yade' or 'pegs'")
