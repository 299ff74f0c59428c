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
                            run_cli, save_paper_figure)
from lmi.simulate import l2_ratios, running_l2_ratio, simulate_saturated, uniform_disturbances
from lmi.record import load_linear_design
from lmi.system import MapFileError
from robustwalk.controllers.outer import MAKE_DESIGN, shipped_design
from robustwalk.figure_style import (BLACK, BLUE, GREEN, GREY, PURPLE, in_paper_style,
                                     paper_figure)


#: Fig. H.6 draws inputs this close (deg) at every step as one line: apart they would not show
EQUAL_INPUTS_DEG = 0.01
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


def _ratio_label(gamma_unit: str | None, running: bool) -> str:
    to = " up to step $k$" if running else ""
    return r"$\|y\|_2 / \|w\|_2$" + to + f" ({gamma_unit or 'units of y per unit of w'})"


@in_paper_style
def draw_fig_h6(res: dict, gamma_unit: str | None = None):
    """Fig. H.6, two columns wide: one run of the saturated linear loop (H.18): (a) the
    running gain of the closed and the open loop against gamma, (b) the inputs (deg) between
    their bounds -nu and +nu. Equal inputs (equal rows of K) are one line, named so."""
    from matplotlib.ticker import MaxNLocator

    from robustwalk.plotting import input_style

    a = res["_arrays"]
    k = np.arange(res["steps"])
    fig = paper_figure("two", 2.5)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(k, running_l2_ratio(a["y_cl"][:1], a["w"][:1])[0], color=BLUE,
             label="closed loop (saturated)")
    ax1.plot(k, running_l2_ratio(a["y_ol"][:1], a["w"][:1])[0], color=BLACK, ls="-.",
             label="open loop (rw)")
    ax1.axhline(res["gamma"], color=GREY, ls="--", lw=0.8, label=r"$\gamma$ of the design")
    ax1.set_ylabel(_ratio_label(gamma_unit, True))
    ax1.set_title("(a) the running gain")
    u_deg = np.degrees(a["u_cl"][0])
    inputs = u_deg.shape[1]
    # inputs within EQUAL_INPUTS_DEG of each other everywhere cannot be told apart: one line
    equal = inputs > 1 and bool(np.all(np.abs(u_deg - u_deg[:, :1]) <= EQUAL_INPUTS_DEG))
    for i in range(1 if equal else inputs):
        name = (" = ".join(f"$u_{j + 1}$" for j in range(inputs))
                + f" (within {EQUAL_INPUTS_DEG:g} deg)") if equal else f"$u_{i + 1}$"
        ax2.step(k, u_deg[:, i], where="post", color=(BLUE, GREEN, PURPLE)[i % 3],
                 label=name, **input_style(i))
    for sign in (1, -1):
        ax2.axhline(sign * res["nu_deg"], color=GREY, ls="--", lw=0.8,
                    label=r"$\pm\nu$" if sign > 0 else None)
    ax2.set_ylabel("input (deg)")
    ax2.set_title("(b) the inputs")
    for ax in (ax1, ax2):
        ax.set_xlabel("step $k$ (steps)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    handles, labels = ax1.get_legend_handles_labels()
    more = ax2.get_legend_handles_labels()
    fig.legend(handles + more[0], labels + more[1], loc="outside lower center",
               ncol=len(labels) + len(more[1]))
    fig.suptitle("Fig. H.6: the saturated linear loop (H.18), one run")
    return fig


@in_paper_style
def draw_fig_h7(res: dict, gamma_unit: str | None = None):
    """Fig. H.7, one column wide: each run's gain, closed and open loop, against gamma."""
    from matplotlib.ticker import MaxNLocator

    a = res["_arrays"]
    fig = paper_figure("one", 2.8)
    ax = fig.subplots()
    runs = np.arange(1, res["runs"] + 1)
    ax.plot(runs, a["r_cl"], "o", ms=2.5, mfc="none", mew=0.6, color=BLUE,
            label="closed loop (saturated)")
    ax.plot(runs, a["r_ol"], "^", ms=2.5, mfc="none", mew=0.6, color=BLACK,
            label="open loop (rw)")
    ax.axhline(res["gamma"], color=GREY, ls="--", lw=0.8, label=r"$\gamma$ of the design")
    ax.set_xlabel("disturbance sequence (index)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(_ratio_label(gamma_unit, False))
    fig.legend(loc="outside lower center", ncol=2)
    fig.suptitle(f"Fig. H.7: {res['runs']} random disturbance sequences")
    return fig


def write_figures(res: dict, out: Path, gamma_unit: str | None = None) -> list[str]:
    """Figs. H.6 and H.7 (PNG and PDF); ``gamma_unit`` the ratio's unit (None: unstated)."""
    make_output_dir(out)
    return (save_paper_figure(draw_fig_h6(res, gamma_unit), out / "fig_h6")
            + save_paper_figure(draw_fig_h7(res, gamma_unit), out / "fig_h7"))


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
        raise UsageError(f"argument --runs/--steps: {args.runs} x {args.steps} would keep "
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
