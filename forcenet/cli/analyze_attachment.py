"""``forcenet analyze attachment FILE``: preferential attachment of new contacts.

Between every pair of consecutive frames (from ``--start`` to ``--stop`` every
``--step``) the contacts born are attachment events; the command fits the
maximum-likelihood kernel ``A(k) ~ k^alpha`` (and/or ``A(s) ~ s^alpha`` for
strengths) with a profile-likelihood interval, and reports the Jeong-Neda-Barabasi
and Newman nonparametric estimates beside it.
"""

from __future__ import annotations

from forcenet.cli._common import (
    add_force,
    add_json,
    add_which,
    check_outputs,
    deprecated,
    save_figure,
    write_json,
)


def register_analyze(subparsers) -> None:
    """Add the ``analyze attachment`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet analyze``; gains ``attachment``, whose
        ``func`` default is :func:`run`.
    """
    p = subparsers.add_parser(
        "attachment",
        help="preferential-attachment kernel of contact births (ML, JNB, Newman)",
        description="Do particles with more contacts (degree k) or more force (strength s, "
        "N) gain new contacts faster? Fits A(k) ~ k^alpha by maximum likelihood (conditional "
        "logit over the particles present, profile-likelihood interval) from the contacts "
        "born between consecutive frames, plus the Jeong-Neda-Barabasi and Newman kernels.",
    )
    p.add_argument("file", help="trajectory file (.gsd)")
    p.add_argument(
        "--by",
        choices=("degree", "strength", "both"),
        default="both",
        help="attachment driven by degree, strength or both (default)",
    )
    p.add_argument("--start", type=int, default=None, help="first frame index")
    p.add_argument("--stop", type=int, default=None, help="stop before this frame index")
    p.add_argument("--step", type=int, default=None, help="use every STEP-th frame")
    p.add_argument("--alpha", type=float, default=0.05, help="1 - confidence level (0.05)")
    p.add_argument(
        "--level",
        type=float,
        default=None,
        help="deprecated: confidence level; use --alpha (= 1 - level)",
    )
    add_which(p, "the strengths s")
    add_json(p)
    p.add_argument("--plot", metavar="PNG", help="write the kernel figure to PNG")
    add_force(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet analyze attachment`` on parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The options of the parser :func:`register_analyze` defines.

    Returns
    -------
    int
        The exit status, 0 on success (:func:`forcenet.cli.main` turns errors into 2).

    Raises
    ------
    forcenet.errors.InputError
        When an option value is out of its range (one line naming the option).
    forcenet.errors.DegenerateDataError
        When the selected frames are fewer than two.
    """
    import forcenet
    from forcenet.errors import DegenerateDataError, InputError
    from forcenet.network import attachment
    from forcenet.network.dynamics import DynamicNetwork

    if args.step is not None and args.step < 1:
        raise InputError(f"--step must be >= 1, got {args.step}")
    if args.level is not None:
        if not 0 < args.level < 1:
            raise InputError(f"--level must lie in (0, 1), got {args.level!r}")
        deprecated("--level L", "--alpha A (A = 1 - L)")
        args.alpha = 1.0 - args.level
    if not 0 < args.alpha < 1:
        raise InputError(f"--alpha must lie in (0, 1), got {args.alpha!r}")
    check_outputs(args, [args.file], "json", "plot")  # before any computation
    which = "normal" if args.normal_only else "total"
    with forcenet.open(args.file) as traj:
        n = len(traj)
        for flag, k, hi in (("--start", args.start, n - 1), ("--stop", args.stop, n)):
            if k is not None and not -n <= k <= hi:
                raise InputError(
                    f"{flag} {k} out of range for {n} frame(s) in {args.file} (valid {-n}..{hi})"
                )
        idx = range(n)[slice(args.start, args.stop, args.step)]
        if len(idx) < 2:
            raise DegenerateDataError(
                f"{args.file}: attachment needs at least two frames, the selection has {len(idx)}"
            )
        net = DynamicNetwork((traj[k] for k in idx), which=which)
    bys = ("degree", "strength") if args.by == "both" else (args.by,)
    out = {"file": str(args.file), "frames": list(idx), "network": net.to_dict()}
    lines = [net.summary()]
    fits, ests = {}, {}
    for by in bys:
        data = attachment.attachment_data(net, by, which=which)
        try:
            fit = attachment.fit_kernel(data, by, alpha=args.alpha)
        except DegenerateDataError as exc:
            lines.append(f"{by}: kernel not identified ({exc})")
            out[by] = {"error": str(exc)}
            continue
        jnb = attachment.jnb_kernel(data, by)
        nwm = attachment.newman_kernel(data, by)
        fits[by], ests[by] = fit, (jnb, nwm)
        lines += [fit.summary(), "  " + jnb.summary(), "  " + nwm.summary()]
        out[by] = {"ml": fit.to_dict(), "jnb": jnb.to_dict(), "newman": nwm.to_dict()}
    print("\n".join(lines))
    if args.json:
        write_json(args.json, out, indent=1)
    if args.plot and fits:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from forcenet import plot

        fig, axes = plt.subplots(
            1, len(fits), figsize=(3.6 * len(fits), 3.2), constrained_layout=True, squeeze=False
        )
        for ax, (by, fit) in zip(axes[0], fits.items()):
            jnb, nwm = ests[by]
            plot.attachment_kernel(nwm, fit, ax=ax, label="contacts")
            plot.attachment_kernel(jnb, None, ax=ax, label="contacts")
            ax.set_title(f"attachment by {by}", fontsize=9)
        save_figure(fig, args.plot)
    return 0
