"""``python -m studies.single_changes``: the outer loop on the robot against its own linear map,
for one drop or rise of the ground (docs/outer_loop.md, "The closed loop against the map").

Each change h walks ``step:h`` (one riser about 1 m ahead, ``robustwalk.terrain``) with
``rw+outer`` on a design file, and the same design's linear loop (H.18) is driven by the same
single landing: w(k*) = h at the section k* whose u is the first to see it, zero elsewhere,
from zeta = 0. Per section k both give u(k) and y(k):

* the robot's y is measured, not predicted: eta(k) - eta* of the section reading for the
  ``eta`` row, and the weighted hip speed of the step u(k) acts in minus that of the flat walk
  before the riser for the ``speed`` row (the rows the design regulates,
  ``poincare.variants``);
* the linear loop's is C zeta + D u + E w of the design's map.

With ``--open-loop`` the robot also walks rw (K = 0), and the figure shows it beside the two.
Reported per change: peak |y| and the RMS difference robot - linear of y and of u.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from robustwalk.cli import (add_gain_argument, add_json_argument, emit_report, make_output_dir,
                            make_parser, output_dir, run_cli, save_paper_figure)

#: the changes walked by default (m): 2, 3 and 5 cm, down and up
DEFAULT_CHANGES = (-0.05, -0.03, -0.02, 0.02, 0.03, 0.05)
#: steps walked: the riser is met at about step 3, and the map's dominant mode decays by
#: about 0.76 a step, so 12 steps show the response die out
DEFAULT_STEPS = 12


@dataclass(frozen=True)
class Response:
    """One change: per section k (``k``), the robot's and the linear loop's u (rad, 2 per
    section) and y (one column per output row), and the robot's rw run if walked."""
    change_m: float
    k: list
    robot_u: np.ndarray
    robot_y: np.ndarray
    linear_u: np.ndarray
    linear_y: np.ndarray
    open_loop_y: np.ndarray | None
    outcome: str

    def record(self) -> dict:
        diff_y = self.robot_y - self.linear_y
        diff_u = self.robot_u - self.linear_u
        out = {"change_m": self.change_m, "outcome": self.outcome, "k": list(self.k),
               "robot_u": self.robot_u.tolist(), "robot_y": self.robot_y.tolist(),
               "linear_u": self.linear_u.tolist(), "linear_y": self.linear_y.tolist(),
               "peak_abs_y": {"robot": np.abs(self.robot_y).max(axis=0).tolist(),
                              "linear": np.abs(self.linear_y).max(axis=0).tolist()},
               "rms_y_difference": np.sqrt(np.mean(diff_y ** 2, axis=0)).tolist(),
               "rms_u_difference_rad": float(np.sqrt(np.mean(diff_u ** 2)))}
        if self.open_loop_y is not None:
            out["open_loop_y"] = self.open_loop_y.tolist()
            out["peak_abs_y"]["open_loop"] = np.abs(self.open_loop_y).max(axis=0).tolist()
        return out


def _walk(design: dict, change: float, model: str, steps: int):
    from robustwalk.walkspec import WalkSpec, run_walk

    run = run_walk(WalkSpec(model=model, controller="rw+outer", terrain=f"step:{change:+g}",
                            steps=steps, gain=design))
    return run.trajectory, run.controller


def _robot_outputs(tr, ctrl, design: dict) -> tuple[list, np.ndarray, np.ndarray]:
    """Sections k, u(k) and the measured y(k) rows of a walk (module docstring)."""
    from poincare.regression import eta_row
    from poincare.rollouts import step_speed

    variant = design.get("variant") or {"outputs": ["eta"], "weights": [1.0]}
    entries = list(ctrl.log)
    ks = [int(e["k"]) for e in entries]
    acting = [int(e["applied_in_step"]) for e in entries]
    speeds = {j: step_speed(tr, j) for j in set(acting)}
    first = min(ks)
    # the flat walk's speed: the two steps before the first landing on the new tread (a
    # period-two orbit), taken from the steps before the change
    changed = [i for i, e in enumerate(entries) if abs(e["xi"][-1]) > 0.005]
    j0 = entries[changed[0]]["applied_in_step"] if changed else acting[-1]
    base = [step_speed(tr, j) for j in (j0 - 3, j0 - 2) if j >= first]
    base = [s for s in base if s is not None]
    speed_star = float(np.mean(base)) if base else 0.0
    rows = []
    for e, j in zip(entries, acting):
        row = []
        for name, weight in zip(variant["outputs"], variant["weights"]):
            if name == "eta":
                row.append(weight * float(eta_row() @ e["xi"]))
            else:
                s = speeds.get(j)
                row.append(np.nan if s is None else weight * (s - speed_star))
        rows.append(row)
    return ks, np.array([e["u"] for e in entries]), np.array(rows)


def linear_response(design: dict, w_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u (steps, 2) in rad, y (steps, p)) of the design's saturated linear loop from zeta = 0,
    w_true(k) the landing at the end of section k's step (for a landing design the map's
    disturbance is w(k+1), which enters the state one section early)."""
    A, B, Bw = (np.asarray(design[k], float) for k in ("A", "B", "Bw"))
    C, D, E = (np.asarray(design[k], float) for k in ("C", "D", "E"))
    K = np.asarray(design["K"], float)
    nu = np.broadcast_to(np.asarray(design["nu_rad"], float), (K.shape[0],))
    inputs = design.get("inputs") or [0, 1]
    landing = bool(design["section"].get("landing", False))
    w_true = np.asarray(w_true, float)
    zeta = np.zeros(A.shape[0])
    us, ys = [], []
    for k in range(len(w_true)):
        w_map = (w_true[k + 1] if k + 1 < len(w_true) else 0.0) if landing else w_true[k]
        if landing and k == 0:
            zeta[-1] = w_true[0]
        u = np.clip(K @ zeta, -nu, nu)
        y = C @ zeta + D @ u + E[:, 0] * (0.0 if landing else w_true[k])
        full = np.zeros(2)
        full[inputs] = u
        us.append(full)
        ys.append(y)
        zeta = A @ zeta + B @ u + Bw[:, 0] * w_map
    return np.array(us), np.array(ys)


def single_change(design: dict, change: float, *, model: str = "detailed",
                  steps: int = DEFAULT_STEPS, open_loop: bool = True) -> Response:
    """The robot and the linear loop after one change of ``change`` m (module docstring)."""
    tr, ctrl = _walk(design, change, model, steps)
    ks, robot_u, robot_y = _robot_outputs(tr, ctrl, design)
    # w(k): the landing that begins the step after section k's, d of section k + 1
    d = [float(e["xi"][-1]) for e in ctrl.log]
    w_true = np.zeros(len(ks))
    big = [i for i in range(1, len(d)) if abs(d[i]) > 0.5 * abs(change)]
    if big:
        w_true[big[0] - 1] = change
    linear_u, linear_y = linear_response(design, w_true)
    open_y = None
    if open_loop:
        zero = {**design, "K": np.zeros_like(np.asarray(design["K"], float)).tolist()}
        tr0, ctrl0 = _walk(zero, change, model, steps)
        _, _, open_y = _robot_outputs(tr0, ctrl0, zero)
        n = min(len(open_y), len(robot_y))
        open_y = open_y[:n]
    return Response(change, ks, robot_u, robot_y, linear_u, linear_y, open_y, str(tr.outcome))


#: inputs this close (deg) in every section are drawn as one line: apart they would not show
EQUAL_INPUTS_DEG = 0.01


def _inputs_equal(responses) -> bool:
    return all(r.robot_u.shape[1] > 1
               and np.all(np.abs(np.degrees(u - u[:, :1])) <= EQUAL_INPUTS_DEG)
               for r in responses for u in (r.robot_u, r.linear_u))


def figure(responses: list[Response], design: dict):
    """Two columns wide: y(k) (one row per output) and u(k) per section, the robot against
    the linear loop, one column per change; the rows share their scale, labelled on the
    left. Inputs equal to within :data:`EQUAL_INPUTS_DEG` are one line, named so."""
    from robustwalk import figure_style as S
    from robustwalk.plotting import input_style

    outputs = (design.get("variant") or {"outputs": ["eta"]})["outputs"]
    rows, cols = len(outputs) + 1, len(responses)
    with S.paper_style():
        fig = S.paper_figure("two", 1.5 * rows + 0.9)
        axes = np.atleast_2d(fig.subplots(rows, cols, sharex=True, sharey="row",
                                          squeeze=False))
        equal = _inputs_equal(responses)
        for j, r in enumerate(responses):
            for i, name in enumerate(outputs):
                ax = axes[i, j]
                ax.plot(r.k, r.robot_y[:, i], "o-", ms=2.5, color=S.controller_colour("rw+outer"),
                        label="robot, rw+outer")
                ax.plot(r.k, r.linear_y[:, i], "s--", ms=2.5, color=S.SKY,
                        label="linear loop")
                if r.open_loop_y is not None:
                    ax.plot(r.k[:len(r.open_loop_y)], r.open_loop_y[:, i], ":",
                            color=S.controller_colour("rw"), label="robot, rw ($K$ = 0)")
                ax.axhline(0.0, color=S.BLACK, lw=0.5)
                if j == 0:
                    ax.set_ylabel(f"{S.SYMBOLS.get(name, name)} (rad/s)")
                if i == 0:
                    ax.set_title(f"{100 * r.change_m:+g} cm, {r.outcome}", loc="center")
            ax = axes[-1, j]
            # robot and linear loop by colour and marker, the inputs by line (equal rows of K:
            # one line; else u_2 thinner and dashed over u_1, plotting.INPUT_STYLES)
            for col in range(1 if equal else r.robot_u.shape[1]):
                name = (" = ".join(f"$u_{c + 1}$" for c in range(r.robot_u.shape[1]))
                        if equal else f"$u_{col + 1}$")
                for source, u, colour, marker in (("robot", r.robot_u, S.BLUE, "o"),
                                                  ("linear", r.linear_u, S.SKY, "s")):
                    ax.plot(r.k, np.degrees(u[:, col]), color=colour, marker=marker,
                            ms=2.5 if col == 0 else 1.5, label=f"{source} {name}",
                            **input_style(col))
            ax.set_xlabel("section $k$ (steps)")
            if j == 0:
                ax.set_ylabel("input (deg)")
        for ax in axes.flat:
            ax.label_outer()
        handles, labels = axes[0, 0].get_legend_handles_labels()
        more = axes[-1, 0].get_legend_handles_labels()
        fig.legend(handles + more[0], labels + more[1], loc="outside lower center",
                   ncol=len(labels) + len(more[1]))
        fig.suptitle("The shipped design on the detailed model against its linear loop, "
                     "after one change of height")
    return fig


def summary_text(record: dict) -> str:
    lines = [f"{'change':>8} {'outcome':>10} {'peak |y| robot':>16} {'linear':>10} "
             f"{'rms dy':>10} {'rms du (deg)':>13}"]
    for r in record["changes"]:
        lines.append(f"{100 * r['change_m']:+7g}cm {r['outcome']:>10} "
                     f"{max(r['peak_abs_y']['robot']):16.3f} "
                     f"{max(r['peak_abs_y']['linear']):10.3f} "
                     f"{max(r['rms_y_difference']):10.3f} "
                     f"{np.degrees(r['rms_u_difference_rad']):13.3f}")
    return "\n".join(lines)


def study(design: dict, *, changes=DEFAULT_CHANGES, model: str = "detailed",
          steps: int = DEFAULT_STEPS, open_loop: bool = True) -> tuple[dict, list[Response]]:
    """Every change of ``changes``; returns (record, responses)."""
    responses = [single_change(design, h, model=model, steps=steps, open_loop=open_loop)
                 for h in changes]
    return {"model": model, "steps": steps, "variant": design.get("variant"),
            "changes": [r.record() for r in responses]}, responses


def _changes(text: str) -> tuple:
    import argparse

    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"comma-separated metres, not {text!r}") from None
    if not values or any(not np.isfinite(v) or v == 0.0 or abs(v) > 0.1 for v in values):
        raise argparse.ArgumentTypeError("each change must be nonzero, at most 0.1 m")
    return values


def build_parser():
    from robustwalk.models import MODELS

    ap = make_parser("python -m studies.single_changes", __doc__.split("\n\n")[0])
    add_gain_argument(ap, "walked on the robot and on its own linear map")
    ap.add_argument("--changes", type=_changes, default=DEFAULT_CHANGES, metavar="H,H,...",
                    help="ground changes (m), e.g. -0.05,0.03")
    ap.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    ap.add_argument("--no-open-loop", action="store_true", help="do not walk rw beside it")
    ap.add_argument("--out", default=None, metavar="DIR", type=output_dir,
                    help="write single_changes.json/.png/.pdf there")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from robustwalk.cli import UsageError, write_json
    from robustwalk.controllers.outer_design import DesignFileError, OuterDesign

    try:
        design = OuterDesign.load(args.gain).record
    except DesignFileError as exc:
        raise UsageError(f"argument --gain: {exc}") from None
    record, responses = study(design, changes=args.changes, model=args.model,
                              open_loop=not args.no_open_loop)
    if args.out is not None:
        out = make_output_dir(args.out)
        write_json(out / "single_changes.json", record)
        fig = figure(responses, design)
        save_paper_figure(fig, out / "single_changes")
    emit_report(record, args.json, lambda r: summary_text(r))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
