"""Figs. H.6-H.7: the saturated linear loop (H.18) of a design under random w(k) in W.

``python -m studies.linear_verification [--gain FILE] [--runs 500] [--steps 100]
[--seed 0] [--json [FILE]] [--out DIR]``. FILE is a design JSON (``python -m lmi``
or ``robustwalk.design``); without --gain, the robot's shipped design
``robustwalk/data/outer_design.json`` (exit 2 until it is generated). Each run draws w(k) uniform in
[-lambda, lambda] from a
SeedSequence child of --seed, starts at xi = 0, and compares ||y||_2/||w||_2 (H.16)
of the saturated closed loop and of the open loop (u = 0) with gamma_min. Figures:
fig_h6 (one run: running ratio against gamma; u(k) in deg against +/- nu) and
fig_h7 (ratios of all runs).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from robustwalk.cli import (add_gain_argument, UsageError, add_json_argument, emit_json,
                            make_output_dir, make_parser, number, output_dir, positive_float,
                            run_cli, save_figure)
from lmi.simulate import l2_ratios, running_l2_ratio, simulate_saturated, uniform_disturbances
from lmi.record import load_linear_design
from lmi.system import MapFileError
from robustwalk.controllers.outer import MAKE_DESIGN, shipped_design


MAX_RUNS = 1_000_000
MAX_STEPS = 100_000
#: every run's sequences w, y (closed and open loop) and u are kept: at most this many bytes
MAX_BYTES = 2**30


def sequence_bytes(g: dict, runs: int, steps: int) -> int:
    """Memory of the float64 sequences :func:`run_study` makes: w, and y and u of the closed
    and of the open loop."""
    sys_ = g["sys"]
    return 8 * runs * steps * (sys_.q + 2 * sys_.p + 2 * sys_.m)


def run_study(g: dict, *, runs: int, steps: int, seed: int, lam: float | None = None) -> dict:
    sys_ = g["sys"]
    lam = g["lambda"] if lam is None else lam
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    w = uniform_disturbances(rng, runs, steps, lam, sys_.q)
    y_cl, u_cl = simulate_saturated(sys_.A, sys_.B, sys_.Bw, sys_.C, g["K"], g["nu"], w,
                                    D=sys_.D, E=sys_.E)
    y_ol, _ = simulate_saturated(sys_.A, sys_.B, sys_.Bw, sys_.C, g["K"], g["nu"], w,
                                 D=sys_.D, E=sys_.E, closed_loop=False)
    r_cl, r_ol = l2_ratios(y_cl, w), l2_ratios(y_ol, w)
    gamma = g["gamma"]
    return {
        "gamma": gamma, "nu_deg": g["nu_deg"], "lambda": lam, "runs": runs, "steps": steps,
        "seed": seed,
        "max_ratio_closed_loop": float(r_cl.max()), "mean_ratio_closed_loop": float(r_cl.mean()),
        "min_ratio_open_loop": float(r_ol.min()), "max_ratio_open_loop": float(r_ol.max()),
        "fraction_closed_below_gamma": float(np.mean(r_cl < gamma)),
        "fraction_open_above_gamma": float(np.mean(r_ol > gamma)),
        "saturated_fraction": float(np.mean(np.abs(u_cl) >= g["nu"] * (1 - 1e-12))),
        "_arrays": {"w": w, "y_cl": y_cl, "y_ol": y_ol, "u_cl": u_cl, "r_cl": r_cl, "r_ol": r_ol},
    }


def write_figures(res: dict, out: Path, gamma_unit: str | None = None) -> list[str]:
    """Figs. H.6 and H.7 (PNG and PDF); ``gamma_unit`` the ratio's unit (None: unstated)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator
    unit = f" ({gamma_unit})" if gamma_unit else " (units of y per unit of w)"
    a = res["_arrays"]
    gamma = res["gamma"]
    k = np.arange(res["steps"])
    make_output_dir(out)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True)
    ax1.plot(k, running_l2_ratio(a["y_cl"][:1], a["w"][:1])[0], label="closed loop (saturated)")
    ax1.plot(k, running_l2_ratio(a["y_ol"][:1], a["w"][:1])[0], label="open loop")
    ax1.axhline(gamma, color="k", ls="--", label=r"$\gamma$")
    ax1.set_ylabel(r"$\|y\|_2 / \|w\|_2$ up to step k" + unit, fontsize=8)
    ax1.legend(fontsize=8)
    u_deg = np.degrees(a["u_cl"][0])
    from robustwalk.plotting import input_style

    for i in range(u_deg.shape[1]):  # equal rows of K: plotting.INPUT_STYLES shows both
        ax2.step(k, u_deg[:, i], where="post", label=fr"$u_{i + 1}$", **input_style(i))
    for s in (1, -1):
        ax2.axhline(s * res["nu_deg"], color="k", ls="--", label=r"$\pm\nu$" if s > 0 else None)
    ax2.set_ylabel("u (deg)")
    ax2.set_xlabel("step k")
    ax2.xaxis.set_major_locator(MaxNLocator(integer=True))
    # outside the panel: the saturated inputs fill it from -nu to +nu
    ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.suptitle("Saturated linear loop (H.18), one run")
    files = []
    for ext in ("png", "pdf"):
        save_figure(fig, out / f"fig_h6.{ext}", dpi=150, bbox_inches="tight")
        files.append(str(out / f"fig_h6.{ext}"))
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    runs = np.arange(1, res["runs"] + 1)
    ax.plot(runs, a["r_cl"], ".", ms=3, label="closed loop (saturated)")
    ax.plot(runs, a["r_ol"], ".", ms=3, label="open loop")
    ax.axhline(gamma, color="k", ls="--", label=r"$\gamma$")
    ax.set_xlabel("run")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(r"$\|y\|_2 / \|w\|_2$" + unit)
    ax.legend(fontsize=8)
    ax.set_title(f"{res['runs']} random disturbance sequences")
    for ext in ("png", "pdf"):
        save_figure(fig, out / f"fig_h7.{ext}", dpi=150, bbox_inches="tight")
        files.append(str(out / f"fig_h7.{ext}"))
    plt.close(fig)
    return files


def build_parser():
    ap = make_parser("python -m studies.linear_verification", __doc__.split("\n\n")[0],
                     epilog=f"Every sequence is kept for the figures: runs x steps x (q + 2 p + "
                            f"2 m) x 8 bytes (56 bytes a run-step on the example map) must stay "
                            f"below {MAX_BYTES // 2**20} MiB.")
    add_gain_argument(ap, "or python -m lmi's, whose saturated linear loop is run")
    ap.add_argument("--runs", type=number(int, 1, MAX_RUNS, why="memory"), default=500,
                    help=f"random disturbance sequences, 1 to {MAX_RUNS:,}")
    ap.add_argument("--steps", type=number(int, 1, MAX_STEPS, why="memory"), default=100,
                    help=f"steps of each sequence, 1 to {MAX_STEPS:,}")
    ap.add_argument("--seed", type=number(int, 0,
                                          why="a numpy SeedSequence takes non-negative seeds"),
                    default=0, help="seed of the SeedSequence the sequences are drawn from, >= 0")
    ap.add_argument("--lambda", dest="lam", type=positive_float, default=None,
                    metavar="M", help="w uniform in [-M, M] (default: the gain file's lambda)")
    ap.add_argument("--out", default="results/linear_verification", metavar="DIR",
                    type=output_dir, help="directory for fig_h6 and fig_h7 (PNG and PDF), "
                                          "created if missing")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    if args.gain is None:
        shipped = shipped_design()
        if shipped is None:
            raise UsageError(f"no --gain given and no robot design shipped yet ({MAKE_DESIGN}"
                             " writes it)")
        args.gain = str(shipped)
    try:
        g = load_linear_design(args.gain)
    except MapFileError as exc:
        raise UsageError(str(exc)) from None
    need = sequence_bytes(g, args.runs, args.steps)
    if need > MAX_BYTES:
        raise UsageError(f"--runs {args.runs} x --steps {args.steps} would keep "
                         f"{need / 2**30:.3g} GiB of sequences in memory; at most "
                         f"{MAX_BYTES // 2**20} MiB")
    res = run_study(g, runs=args.runs, steps=args.steps, seed=args.seed, lam=args.lam)
    from studies.tradeoff import gamma_unit_of

    res["files"] = write_figures(res, Path(args.out), gamma_unit_of(args.gain))
    res["gain_file"] = args.gain
    res.pop("_arrays")
    emit_json(res, args.json)
    if args.json != "-":
        print(f"gamma = {res['gamma']:.5g}; closed loop max ratio "
              f"{res['max_ratio_closed_loop']:.5g} "
              f"({100 * res['fraction_closed_below_gamma']:.1f}% below gamma); open loop ratio "
              f"{res['min_ratio_open_loop']:.5g}..{res['max_ratio_open_loop']:.5g} "
              f"({100 * res['fraction_open_above_gamma']:.1f}% above gamma); "
              f"u saturated {100 * res['saturated_fraction']:.1f}% of steps")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
