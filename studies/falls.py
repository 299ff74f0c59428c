"""Why a controller falls on the App. H.4 random terrain: where, how fast, how it landed.

``python -m studies.falls DIR [--controller rw] [--model detailed] [--json [FILE]]
[--out FIGDIR]``.

Reads the runs a ``studies.random_terrain`` study stored in DIR
(``DIR/runs/MODEL/CONTROLLER/SEED.json``, each with its per-step record, ``per_step``) and
compares the step each failed run ended in, its *fall step*, with the steps the runs survived
(every step from the first landing on that is not a fall step). H.4 sorts the failures into
falling back, tripping and slipping; this says where on the terrain each happens and in what
state the robot met it:

* where: the sign of the fall step's ground-height change (drop, flat, rise) and of the step
  before it; the streak of same-sign terrain steps the robot was in (e.g. the third drop in
  a row; a second step on one tread stays in its streak); the riser ahead of the fall step's
  stance toe (within one step: the one its swing leg had to cross); and, per sign and per
  streak, falls per step taken (a hazard) and the hip's speed over the survived steps (what
  a run of drops builds up);
* the state: the hip's mean speed over the step, and the hip rate, torso angle q_T (a forward
  lean is q_T < 0) and its rate at the step's start, at the fall step, at the step before it
  and at the survived steps (median and quartiles);
* the landing: the new stance toe's lift-offs after touchdown, its airborne time and the peak
  normal force in the first 100 ms (``studies.per_step.touchdown_contact``), on fall
  steps and on survived steps (all, and on flat ground, drops and rises);
* all of it per cause as well.

``--out FIGDIR`` writes the figure (``falls.png``, ``falls.pdf``) and ``falls_steps.csv``, one
row per step of every run. The analysis uses every run stored in DIR for the model and
controller under the current protocol (runs stored under an older one are counted and left out;
running the study again walks them again); it refuses runs of more than one gait.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from robustwalk.cli import (UsageError, add_json_argument, emit_json, make_output_dir, make_parser,
                            output_dir, run_cli, save_paper_figure, write_text)
from robustwalk.terrain import H4_HEIGHTS, random_spec
from studies.per_step import ADDED_PER_STEP, PER_STEP_DECIMALS
from robustwalk.models import MODELS
from studies.random_terrain import PROTOCOL_VERSION
from studies.falls_figure import falls_figure
from studies.storage import run_path, runs_csv
from robustwalk.simulator.outcomes import FailureCause, Outcome

#: the signs of a ground-height change, as the tables name them
SIGNS = ("drop", "flat", "rise")
#: failure causes in the order the tables and the figure give them (the simulator's, H.4's
#: three first)
CAUSES = tuple(FailureCause)
#: what the state columns of a step are, for the tables (column, label, unit factor, unit)
STATE_COLUMNS = (
    ("hip_speed_mps", "hip speed, mean over the step", 1.0, "m/s"),
    ("hip_rate_start_mps", "hip rate at the step start", 1.0, "m/s"),
    ("torso_rad", "torso q_T at the step start", 180.0 / math.pi, "deg"),
    ("torso_rate_radps", "torso rate at the step start", 180.0 / math.pi, "deg/s"),
)
TOUCHDOWN_COLUMNS = (
    ("td_liftoffs", "lift-offs in 100 ms after touchdown", 1.0, ""),
    ("td_airborne_s", "airborne time in those 100 ms", 1000.0, "ms"),
    ("td_peak_force_n", "peak normal force in those 100 ms", 1.0, "N"),
)
STEP_CSV_FIELDS = ("terrain_seed", "cause", "kind", *PER_STEP_DECIMALS, "previous_change_m",
                   "streak_sign", "streak_length", "streak_change_m", "ahead_change_m",
                   "ahead_distance_m")


def sign_of(change: float | None) -> str | None:
    """"drop", "flat" or "rise" for a height change (m); None for none."""
    if change is None:
        return None
    return "drop" if change < 0.0 else "rise" if change > 0.0 else "flat"


# --------------------------------------------------------------------------------------------
# Reading a study
# --------------------------------------------------------------------------------------------

def load_runs(directory: Path, model: str, controller: str) -> tuple[list[dict], int]:
    """The runs stored in ``directory`` for ``model`` and ``controller`` under the current
    protocol, in terrain-seed order, and how many stored runs were of an older protocol.
    Raises :class:`UsageError` (exit 2) when there is nothing to analyse, a run file is not a
    run, or the runs are of more than one gait."""
    folder = run_path(directory, model, controller, 0).parent
    files = sorted(folder.glob("*.json"), key=lambda p: (len(p.stem), p.stem))
    if not files:
        raise UsageError(f"no stored runs of controller {controller!r} on the {model} model in "
                         f"{directory} (nothing in {folder})")
    runs, older = [], 0
    for path in files:
        try:
            record = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise UsageError(f"cannot read stored run {path}: {exc}") from None
        if not isinstance(record, dict) or not isinstance(record.get("protocol"), dict):
            raise UsageError(f"{path} is not a stored run of studies.random_terrain")
        if record["protocol"].get("version") != PROTOCOL_VERSION:
            older += 1
            continue
        _check_record(record, path)
        runs.append(record)
    if not runs:
        raise UsageError(f"the {older} runs stored in {folder} were walked under an older "
                         "protocol, without per-step records: run studies.random_terrain on "
                         f"{directory} again (it walks them again)")
    gaits = sorted({r["protocol"].get("gait_sha256") for r in runs}, key=str)
    if len(gaits) > 1:
        raise UsageError(f"the runs in {folder} were walked with {len(gaits)} gaits "
                         f"({', '.join(map(str, gaits))}): run studies.random_terrain on "
                         f"{directory} again so that every run has the current gait")
    return runs, older


def _check_record(record: dict, path: Path) -> None:
    """A stored run of the current protocol has what the analysis reads."""
    for field in ("terrain_seed", "outcome", "cause", "per_step"):
        if field not in record:
            raise UsageError(f"stored run {path} has no {field!r}")
    steps = record["per_step"]
    lengths = ({len(steps.get(c) or []) for c in PER_STEP_DECIMALS
                if c not in ADDED_PER_STEP or c in steps} if isinstance(steps, dict) else {0})
    if len(lengths) != 1 or 0 in lengths:
        raise UsageError(f"stored run {path}: its per-step record is not one value per step "
                         f"in each of {', '.join(PER_STEP_DECIMALS)}")


def step_rows(runs: list[dict]) -> list[dict]:
    """One row per step of every run: the per-step record's values, the run's seed and cause,
    ``kind`` ("fall": the step a failed run ended in; "survived": a step from the first
    landing on that is not one; "start": step 0, the stored start), the previous step's
    height change, the streak of same-sign terrain steps the step is in (``streak_sign``,
    ``streak_length``, ``streak_change_m``: the same-sign run of the last nonzero change at or
    before it, "none" before any) and the riser ahead of its stance toe (``ahead_change_m``,
    ``ahead_distance_m``; H.4's terrain of the run's seed)."""
    from robustwalk.terrain import parse_terrain

    rows = []
    for run in runs:
        steps = run["per_step"]
        n = len(steps["step"])
        heights = run["protocol"].get("heights_m", H4_HEIGHTS)
        ground = parse_terrain(random_spec(run["terrain_seed"], heights))
        riser_x, _, _ = ground.risers()
        streak_sign, streak_length, streak_change = "none", 0, 0.0
        for i in range(n):
            # (a column added since the run was stored reads None)
            row = {c: steps[c][i] if c in steps else None for c in PER_STEP_DECIMALS}
            row["terrain_seed"] = run["terrain_seed"]
            row["cause"] = run["cause"]
            fell = run["outcome"] != Outcome.COMPLETED and i == n - 1
            row["kind"] = "fall" if fell else "start" if steps["step"][i] == 0 else "survived"
            row["previous_change_m"] = steps["height_change_m"][i - 1] if i else None
            if row["same_sign_run"]:  # a flat step stays in the streak it is in
                streak_sign = sign_of(row["height_change_m"])
                streak_length, streak_change = row["same_sign_run"], row["same_sign_change_m"]
            row["streak_sign"], row["streak_length"] = streak_sign, streak_length
            row["streak_change_m"] = streak_change
            ahead = riser_x[riser_x > row["toe_x_m"]]
            if ahead.size:
                row["ahead_change_m"] = float(ground.height(ahead[0])
                                              - ground.height(row["toe_x_m"]))
                row["ahead_distance_m"] = float(ahead[0] - row["toe_x_m"])
            else:
                row["ahead_change_m"] = row["ahead_distance_m"] = None
            rows.append(row)
    return rows


# --------------------------------------------------------------------------------------------
# The analysis
# --------------------------------------------------------------------------------------------

def describe(values) -> dict:
    """``n``, ``median`` and the quartiles ``q1``, ``q3`` (numpy's linear interpolation) of the
    values that are not None; None for each statistic of no values."""
    v = np.array([x for x in values if x is not None], float)
    if v.size == 0:
        return {"n": 0, "median": None, "q1": None, "q3": None}
    q1, median, q3 = np.percentile(v, [25.0, 50.0, 75.0])
    return {"n": int(v.size), "median": float(median), "q1": float(q1), "q3": float(q3)}


def _count_by(rows, key, labels) -> dict:
    return {label: sum(1 for r in rows if key(r) == label) for label in labels}


def _streak_key(row) -> str:
    """The streak a step is in, as a table key: "drop 2" (the second drop in a row), "rise 1",
    "none" (no height change yet)."""
    return ("none" if row["streak_sign"] == "none"
            else f"{row['streak_sign']} {row['streak_length']}")


def _streak_keys(rows) -> list[str]:
    keys = {_streak_key(r) for r in rows}
    order = lambda k: (0, 0) if k == "none" else (1 if k.startswith("drop") else 2,
                                                  int(k.split()[1]))
    return sorted(keys, key=order)


def _liftoff_counts(rows) -> dict:
    """How many landings had 0, 1, 2, ... lift-offs."""
    values = [r["td_liftoffs"] for r in rows if r["td_liftoffs"] is not None]
    return {str(k): values.count(k) for k in range(max(values) + 1)} if values else {}


def _where(falls, step_length) -> dict:
    """Where the falls happened: counts by sign, by streak and by the riser ahead."""
    previous = {p: _count_by([f for f in falls if sign_of(f["previous_change_m"]) == p],
                             lambda r: sign_of(r["height_change_m"]), SIGNS) for p in SIGNS}

    def ahead(row):
        d = row["ahead_distance_m"]
        return sign_of(row["ahead_change_m"]) if d is not None and d <= step_length else "none"

    return {
        "fall_step": _count_by(falls, lambda r: sign_of(r["height_change_m"]), SIGNS),
        "previous_then_fall": previous,
        "streak_at_fall": {k: sum(1 for f in falls if _streak_key(f) == k)
                           for k in _streak_keys(falls)},
        "riser_ahead": _count_by(falls, ahead, ("drop", "rise", "none")),
    }


def _state(falls, before, survived=None) -> dict:
    out = {}
    for column, *_ in STATE_COLUMNS:
        entry = {"fall": describe(r[column] for r in falls),
                 "before_fall": describe(r[column] for r in before)}
        if survived is not None:
            entry["survived"] = describe(r[column] for r in survived)
        out[column] = entry
    return out


def _touchdown(groups: dict) -> dict:
    out = {}
    for column, *_ in TOUCHDOWN_COLUMNS:
        out[column] = {name: describe(r[column] for r in rows) for name, rows in groups.items()}
    out["td_liftoffs_counts"] = {name: _liftoff_counts(rows) for name, rows in groups.items()}
    out["with_liftoff_fraction"] = {
        name: (sum(1 for r in rows if (r["td_liftoffs"] or 0) > 0)
               / max(1, sum(1 for r in rows if r["td_liftoffs"] is not None))
               if any(r["td_liftoffs"] is not None for r in rows) else None)
        for name, rows in groups.items()}
    return out


def analyse(runs: list[dict]) -> dict:
    """The fall analysis of a study's stored runs (see the module docstring); the JSON
    object of ``--json`` less what the command adds (paths, skipped runs)."""
    rows = step_rows(runs)
    falls = [r for r in rows if r["kind"] == "fall"]
    survived = [r for r in rows if r["kind"] == "survived"]
    by_run = {}
    for r in rows:
        by_run.setdefault(r["terrain_seed"], []).append(r)
    before = [by_run[f["terrain_seed"]][-2] for f in falls if len(by_run[f["terrain_seed"]]) > 1]
    taken = falls + survived  # every step that began with a landing (and the rare fall in step 0)
    lengths = [r["toe_x_m"] - p["toe_x_m"] for steps in by_run.values()
               for p, r in zip(steps, steps[1:]) if r["kind"] == "survived"]
    step_length = float(np.median(lengths)) if lengths else 0.0
    causes = {c: sum(1 for f in falls if f["cause"] == c) for c in CAUSES}
    causes.update({c: sum(1 for f in falls if f["cause"] == c)
                   for c in sorted({f["cause"] for f in falls} - set(CAUSES), key=str)})
    steps_by_sign = _count_by(taken, lambda r: sign_of(r["height_change_m"]), SIGNS)
    where = _where(falls, step_length)
    where["steps_by_sign"] = steps_by_sign
    where["falls_per_step"] = {s: (where["fall_step"][s] / steps_by_sign[s]
                                   if steps_by_sign[s] else None) for s in SIGNS}
    keys = _streak_keys(taken)
    where["steps_by_streak"] = {k: sum(1 for r in taken if _streak_key(r) == k) for k in keys}
    where["falls_per_step_by_streak"] = {
        k: sum(1 for f in falls if _streak_key(f) == k) / where["steps_by_streak"][k]
        for k in keys}
    # the speed a streak builds up: the hip's mean speed over each survived step, by streak
    where["speed_by_streak"] = {k: describe([r["hip_speed_mps"] for r in survived
                                             if _streak_key(r) == k]) for k in keys}
    touchdown_groups = {"fall": falls, "survived": survived}
    for s in SIGNS:
        touchdown_groups[f"survived_{s}"] = [r for r in survived
                                             if sign_of(r["height_change_m"]) == s]
    per_cause = {}
    for cause in (c for c in causes if causes[c]):
        mine = [f for f in falls if f["cause"] == cause]
        mine_before = [by_run[f["terrain_seed"]][-2] for f in mine
                       if len(by_run[f["terrain_seed"]]) > 1]
        per_cause[cause] = {"failures": len(mine), "where": _where(mine, step_length),
                            "state": _state(mine, mine_before),
                            "touchdown": _touchdown({"fall": mine})}
    return {
        "runs": len(runs),
        "completed": sum(1 for r in runs if r["outcome"] == Outcome.COMPLETED),
        "failures": len(falls),
        "causes": causes,
        "steps": {"fall": len(falls), "survived": len(survived)},
        "step_length_m": step_length,
        "where": where,
        "state": _state(falls, before, survived),
        "touchdown": _touchdown(touchdown_groups),
        "per_cause": per_cause,
        "terrain_seeds": [r["terrain_seed"] for r in runs],
        "gait_sha256": runs[0]["protocol"].get("gait_sha256") if runs else None,
    }


# --------------------------------------------------------------------------------------------
# Outputs: the report, the step table, the figure
# --------------------------------------------------------------------------------------------

def _stat(d: dict, factor: float = 1.0, digits: int = 2) -> str:
    if not d["n"]:
        return "n/a"
    f = lambda v: f"{factor * v:.{digits}f}"
    return f"{f(d['median'])} [{f(d['q1'])}, {f(d['q3'])}] (n={d['n']})"


def format_report(a: dict) -> str:
    """The analysis as text (medians with their quartiles in brackets)."""
    lines = [f"{a['runs']} runs: {a['completed']} completed, {a['failures']} failed: "
             + ", ".join(f"{c} {n}" for c, n in a["causes"].items() if n)]
    w = a["where"]
    lines.append("fall step's height change: " + ", ".join(
        f"{s} {w['fall_step'][s]} of {w['steps_by_sign'][s]} steps" for s in SIGNS))
    lines.append("previous step -> fall step: " + ", ".join(
        f"{p}->{s} {w['previous_then_fall'][p][s]}" for p in SIGNS for s in SIGNS
        if w["previous_then_fall"][p][s]))
    lines.append("streak of same-sign terrain steps at the fall: " + ", ".join(
        f"{k} {n} of {w['steps_by_streak'].get(k, 0)}" for k, n in w["streak_at_fall"].items()))
    lines.append("hip speed over survived steps by streak (m/s, median): " + ", ".join(
        f"{k} {d['median']:.2f} (n={d['n']})" for k, d in w["speed_by_streak"].items()
        if d["n"]))
    lines.append("riser ahead within one step (%.2f m): " % a["step_length_m"] + ", ".join(
        f"{k} {n}" for k, n in w["riser_ahead"].items()))
    lines.append("")
    lines.append(f"{'':<36}{'fall step':>30}{'step before':>30}{'survived steps':>30}")
    for column, label, factor, unit in STATE_COLUMNS:
        e = a["state"][column]
        lines.append(f"{label + f' ({unit})':<36}" + "".join(
            f"{_stat(e[g], factor):>30}" for g in ("fall", "before_fall", "survived")))
    lines.append("")
    t = a["touchdown"]
    groups = ("fall", "survived", "survived_flat", "survived_drop", "survived_rise")
    lines.append(f"{'touchdown':<36}" + "".join(f"{g.replace('survived_', 'surv. '):>28}"
                                                 for g in groups))
    for column, label, factor, unit in TOUCHDOWN_COLUMNS:
        lines.append(f"{label + (f' ({unit})' if unit else ''):<36}" + "".join(
            f"{_stat(t[column][g], factor, 0 if column != 'td_liftoffs' else 1):>28}"
            for g in groups))
    share = t["with_liftoff_fraction"]
    lines.append(f"{'landings with a lift-off':<36}" + "".join(
        f"{'n/a' if share[g] is None else f'{100 * share[g]:.0f} %':>28}" for g in groups))
    for cause, c in a["per_cause"].items():
        lines.append("")
        cw = c["where"]
        lines.append(f"{cause} ({c['failures']}): fall step " + ", ".join(
            f"{s} {cw['fall_step'][s]}" for s in SIGNS) + "; streak " + ", ".join(
            f"{k} {n}" for k, n in cw["streak_at_fall"].items()) + "; riser ahead " + ", ".join(
            f"{k} {n}" for k, n in cw["riser_ahead"].items()))
        for column, label, factor, unit in STATE_COLUMNS:
            e = c["state"][column]
            lines.append(f"  {label + f' ({unit})':<34}{_stat(e['fall'], factor):>30}"
                         f"{_stat(e['before_fall'], factor):>30}")
        td = c["touchdown"]
        lines.append(f"  {'lift-offs at its landing':<34}"
                     f"{_stat(td['td_liftoffs']['fall'], 1.0, 1):>30}")
    return "\n".join(lines)


def steps_csv(rows: list[dict]) -> str:
    return runs_csv(rows, STEP_CSV_FIELDS)


def write_outputs(rows: list[dict], analysis: dict, out: Path, title: str = "") -> list[str]:
    """``falls.png``, ``falls.pdf`` and ``falls_steps.csv`` in ``out`` (atomically)."""
    make_output_dir(out)
    files = [str(write_text(out / "falls_steps.csv", steps_csv(rows)))]
    return files + save_paper_figure(falls_figure(rows, analysis, title), out / "falls")


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------

def study_dir(text: str) -> str:
    """argparse type: an existing directory (a study's ``--out``)."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"study directory {text} does not exist")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is not a directory (expected a study's --out)")
    return text


def build_parser():
    from robustwalk.controllers.registry import ALL_CONTROLLERS as CONTROLLERS

    ap = make_parser("python -m studies.falls", __doc__.split("\n\n")[0],
                     epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("dir", metavar="DIR", type=study_dir,
                    help="a studies.random_terrain --out directory")
    ap.add_argument("--controller", choices=CONTROLLERS, default="rw",
                    help="whose runs to analyse")
    ap.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    ap.add_argument("--out", metavar="FIGDIR", type=output_dir, default=None,
                    help="directory for falls.png, falls.pdf and falls_steps.csv, created if "
                         "missing (default: no figure)")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    runs, older = load_runs(Path(args.dir), args.model, args.controller)
    analysis = analyse(runs)
    report = {"dir": args.dir, "model": args.model, "controller": args.controller,
              "older_protocol_runs": older, **analysis}
    if args.out is not None:
        title = (f"{args.controller} on the {args.model} model, {analysis['runs']} H.4 terrains")
        report["files"] = write_outputs(step_rows(runs), analysis, Path(args.out), title)
    emit_json(report, args.json)
    if args.json != "-":
        if older:
            print(f"({older} runs stored under an older protocol left out)")
        print(format_report(analysis))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
