"""SPEC's command-line contract, command by command (issue: bad paths and values rejected up
front with one line, clean Ctrl-C, pure JSON, a robot that starts on any terrain).

Most cases run the command's ``main`` in-process (an exit-2 case stops before any work, so it
is cheap); Ctrl-C runs each command in a subprocess and interrupts it with SIGINT.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import lmi.__main__ as lmi_command
import lmi.example as lmi_example
import robustwalk.bench as bench_command
import robustwalk.design as design_command
import robustwalk.gait.__main__ as gait_command
import robustwalk.reflexes.optimise_recovery as recovery_command
import robustwalk.reflexes.optimise_step_down as step_down_command
import robustwalk.reflexes.optimise_step_up as step_up_command
import robustwalk.params.__main__ as params_command
import robustwalk.walk as walk_command
import studies.attenuation as attenuation_command
import studies.blind_steps as blind_steps_command
import studies.convergence as convergence_command
import studies.courses as courses_command
import studies.falls as falls_command
import studies.figures as figures_command
import studies.integrator_agreement as agreement_command
import studies.landings as landings_command
import studies.linear_verification as lv_command
import studies.random_terrain as random_terrain_command
import studies.recovery_walks as recovery_walks_command
import studies.recheck as recheck_command
import studies.roughness as roughness_command
import studies.single_changes as single_changes_command
import studies.step_down_walks as step_down_walks_command
import studies.tradeoff as tradeoff_command
from lmi.cli import UsageError, check_output_file
from lmi.system import example_system_path

ROOT = Path(__file__).resolve().parents[1]
GAIT = ROOT / "robustwalk" / "data" / "gait.json"

#: every command: its main, the arguments it needs besides the ones under test
COMMANDS = {
    "params": (params_command.main, []),
    "bench": (bench_command.main, ["--quick"]),
    "gait": (gait_command.main, ["--check"]),
    "optimise_step_down": (step_down_command.main, ["--check"]),
    "optimise_step_up": (step_up_command.main, ["--check"]),
    "optimise_recovery": (recovery_command.main, ["--check"]),
    "walk": (walk_command.main, ["--steps", "2", "--no-progress"]),
    "lmi": (lmi_command.main, ["--nu", "5.14"]),
    "lmi.example": (lmi_example.main, []),
    "design": (design_command.main, ["--nu", "5.14", "--model", "design", "--delay", "0.15",
                                     "--no-landing", "--rollouts", "40",
                                     "--jobs", "1", "--no-progress"]),  # and --out, --cache
    "tradeoff": (tradeoff_command.main, ["--points", "2"]),
    "linear_verification": (lv_command.main, ["--runs", "20"]),
    "figures": (figures_command.main, ["--quick"]),
    "convergence": (convergence_command.main, ["--terrains", "flat", "--factors", "1", "--steps",
                                               "1"]),
    "random_terrain": (random_terrain_command.main, ["--runs", "1", "--model", "design",
                                                     "--no-progress"]),
    "falls": (falls_command.main, ["--model", "design"]),  # and a study's directory
    "attenuation": (attenuation_command.main, ["--sequences", "1", "--steps", "1", "--model",
                                               "design", "--no-progress"]),
    "courses": (courses_command.main, ["--courses", "bump7", "--model", "design",
                                       "--no-progress"]),
    "landings": (landings_command.main, ["--runs", "1", "--steps", "2", "--no-progress"]),
    "blind_steps": (blind_steps_command.main, ["drops", "--heights", "0.06", "--steps", "1",
                                               "--no-progress"]),
    "step_down_walks": (step_down_walks_command.main, ["--controllers", "rw", "--steps", "1"]),
    "recovery_walks": (recovery_walks_command.main, []),
    "roughness": (roughness_command.main, ["--levels", "0.015:0.05,0.02:0.065", "--runs", "1",
                                           "--model", "design", "--controllers", "rw,rw-clamped",
                                           "--no-progress"]),
    "recheck": (recheck_command.main, ["--factor", "2", "--falls", "--no-progress"]),
    "integrator_agreement": (agreement_command.main, ["--set", "h4", "--runs", "1",
                                                      "--stored-reference-only",
                                                      "--no-progress"]),  # and --out
    "single_changes": (single_changes_command.main, ["--changes=0.02", "--model", "design",
                                                     "--no-open-loop"]),
}


@pytest.fixture(scope="module")
def gain_file(tmp_path_factory) -> Path:
    """A design file for linear_verification: the example map with a small gain."""
    d = json.loads(example_system_path().read_text())
    d.update({"K": (0.01 * np.ones((2, 24))).tolist(), "nu_deg": 5.14, "gamma_min": 3.0})
    path = tmp_path_factory.mktemp("gain") / "gain.json"
    path.write_text(json.dumps(d))
    return path


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    """A random-terrain study for studies.falls: one design-model run (ends in a few steps)."""
    out = tmp_path_factory.mktemp("study") / "study"
    assert random_terrain_command.main(["--runs", "1", "--model", "design", "--no-progress",
                                        "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def inputs(gain_file, study_dir, tmp_path_factory):
    """The input files the commands need: a design file, a study's directory; and where
    the design command writes (its --out, its rollout cache)."""
    return SimpleNamespace(gain=gain_file, study=study_dir,
                           design=tmp_path_factory.mktemp("design"))


def _argv(name: str, inputs, extra: list[str]) -> tuple:
    main, base = COMMANDS[name]
    if name == "linear_verification":
        base = base + ["--gain", str(inputs.gain)]
    if name in ("falls", "recheck"):
        base = [str(inputs.study)] + base
    if name == "design":
        base = base + ["--out", str(inputs.design / "d.json"), "--cache",
                       str(inputs.design / "cache")]
    if name == "integrator_agreement":
        base = base + ["--out", str(inputs.design / "agreement")]
    return main, base + extra


def _run(main, argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, out, err, expected_code=2):
    assert code == expected_code, err
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert out == ""


# --------------------------------------------------------------------------------------------
# output paths: checked before any work
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(COMMANDS))
def test_json_onto_a_directory_or_into_a_missing_one_exits_2(name, tmp_path, inputs, capsys):
    existing = tmp_path / "existing"
    existing.mkdir()
    for target, words in ((existing, "is a directory"),
                          (tmp_path / "missing" / "x.json", "does not exist")):
        main, argv = _argv(name, inputs, ["--json", str(target)])
        code, out, err = _run(main, argv, capsys)
        _one_line_error(code, out, err)
        assert words in err
    assert list(existing.iterdir()) == [] and not (tmp_path / "missing").exists()


@pytest.mark.parametrize("name, option", [("tradeoff", "--out"), ("linear_verification", "--out"),
                                          ("figures", "--out"), ("walk", "--plot"),
                                          ("random_terrain", "--out"), ("falls", "--out"),
                                          ("attenuation", "--out"), ("courses", "--out")])
def test_other_outputs_are_checked_too(name, option, tmp_path, inputs, capsys):
    a_file = tmp_path / "a_file.png"
    a_file.write_text("")
    target = str(a_file) if option == "--out" else str(tmp_path)  # a file for a dir, and back
    main, argv = _argv(name, inputs, [option, target])
    code, out, err = _run(main, argv, capsys)
    _one_line_error(code, out, err)
    assert "not a directory" in err or "is a directory" in err
    main, argv = _argv(name, inputs, [option, str(a_file / "below.png")])
    code, out, err = _run(main, argv, capsys)
    _one_line_error(code, out, err)
    assert "not a directory" in err
    assert a_file.read_text() == ""


def test_gait_optimize_checks_out_first_and_needs_an_explicit_target(tmp_path, capsys):
    code, out, err = _run(gait_command.main, ["--optimize", "--out", str(tmp_path)], capsys)
    _one_line_error(code, out, err)
    code, out, err = _run(gait_command.main, ["--optimize"], capsys)
    _one_line_error(code, out, err)
    assert "--overwrite-packaged" in err


def test_an_unwritable_directory_is_refused_before_any_work(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == ro
                        else real_access(p, mode))
    with pytest.raises(UsageError, match="not writable"):
        check_output_file(str(ro / "x.json"))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
@pytest.mark.parametrize("name, option", [("params", "--json"), ("walk", "--plot"),
                                          ("tradeoff", "--out")])
def test_a_read_only_directory_exits_2(name, option, tmp_path, inputs, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        main, argv = _argv(name, inputs, [option, str(ro / "x.png")])
        code, out, err = _run(main, argv, capsys)
        _one_line_error(code, out, err)
        assert "not writable" in err and list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_files_are_written_0644_less_the_umask(tmp_path, capsys):
    js, png = tmp_path / "w.json", tmp_path / "w.png"
    old = os.umask(0o027)
    try:
        code, _, err = _run(walk_command.main, ["--steps", "1", "--no-progress", "--json", str(js),
                                                "--plot", str(png)], capsys)
    finally:
        os.umask(old)
    assert code == 0, err
    for path in (js, png):
        assert path.stat().st_mode & 0o777 == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.json", "w.png"]  # no temporaries


# --------------------------------------------------------------------------------------------
# values and input files
# --------------------------------------------------------------------------------------------

def _gait_variant(tmp_path: Path, name: str, edit) -> Path:
    text = GAIT.read_text()
    path = tmp_path / f"{name}.json"
    path.write_text(edit(text, json.loads(text)))
    return path


def _with(key, value):
    def edit(_text, d):
        d[key] = value
        return json.dumps(d)
    return edit


def _nan_in_alpha(row):
    def edit(_text, d):
        d["alpha"][row][2] = float("nan")
        return json.dumps(d)
    return edit


GAIT_FILES = {
    "truncated": (lambda text, _d: text[:300], "malformed JSON"),
    "wrong_shape": (_with("alpha", [[1.0, 2.0, 3.0]]), "'alpha' must be 4 x 6"),
    "empty_object": (lambda _t, _d: "{}", "no 'theta_plus'"),
    "a_list": (lambda _t, _d: "[1, 2]", "JSON object"),
    "bad_law": (_with("law", "zz"), "'law' must be one of ct, pd"),
    "inf_theta_plus": (lambda t, d: t.replace(str(d["theta_plus"]), "Infinity", 1),
                       "Infinity is not a finite number"),
    "nan_alpha_row0": (_nan_in_alpha(0), "NaN is not a finite number"),
    "nan_alpha_row1": (_nan_in_alpha(1), "NaN is not a finite number"),
    "theta_order": (_with("theta_plus", 1.0), "must be below theta_minus"),
}


@pytest.mark.parametrize("case", list(GAIT_FILES))
@pytest.mark.parametrize("command", ["walk", "gait"])
def test_bad_gait_files_exit_2(command, case, tmp_path, capsys):
    edit, words = GAIT_FILES[case]
    path = _gait_variant(tmp_path, case, edit)
    argv = (["--gait", str(path), "--no-progress"] if command == "walk"
            else ["--check", "--gait", str(path)])
    main = walk_command.main if command == "walk" else gait_command.main
    code, out, err = _run(main, argv, capsys)
    _one_line_error(code, out, err)
    assert words in err


#: (command, its arguments, words of the message); later flags override the command's own
BOUNDS = [
    ("tradeoff", ["--points", "1000000000"], "<= 1000"),
    ("linear_verification", ["--runs", "1000000000"], "<= 1000000"),
    ("linear_verification", ["--runs", "1000000", "--steps", "100000"], "GiB"),
    ("linear_verification", ["--seed", "-1"], ">= 0"),
    ("lmi", ["--nu", "1e9"], "<= 180"),
    ("lmi", ["--nu", "-1"], "> 0"),
    ("design", ["--rollouts", "1000000"], "<= 100000"),
    ("design", ["--nu", "-1"], "> 0"),
    ("design", ["--outputs", "torque"], "outputs must be"),
    ("design", ["--inputs", "alpha3"], "give alpha1, alpha2 or both"),
    ("design", ["--delay", "0", "--landing"], "landing needs a delayed section"),
    ("design", ["--delay", "0.5"], "<= 0.3"),
    ("design", ["--gamma-factor", "0.5"], ">= 1"),
    ("random_terrain", ["--gain", "/nonexistent/design.json"], "gain file not found"),
    ("single_changes", ["--changes=0.2"], "at most 0.1 m"),
    ("recheck", ["--controllers", "rw+outer+re"], "the study has no rw+outer+re"),
    ("walk", ["--terrain", "step:1e9"], "at most 0.5 m"),
    ("walk", ["--steps", "100000"], "<= 1000"),
    ("walk", ["--integrator", "euler"], "invalid choice: 'euler'"),
    ("integrator_agreement", ["--integrators", "euler"], "unknown integrator 'euler'"),
    ("walk", ["--thetas", "thesis"], "argument --thetas: goes with --controller fsm"),
    ("walk", ["--controller", "fsm", "--thetas", "best"], "invalid choice: 'best'"),
    ("courses", ["--controller", "rw", "--thetas", "thesis"],
     "argument --thetas: goes with --controller fsm"),
    ("optimise_step_up", ["--maxfev", "2"], "maxfev"),
    ("optimise_recovery", ["--protocol", "detailed-landing"], "invalid choice"),
    ("optimise_step_down", ["--protocol", "detailed-landing"],
     "argument --check: reads the design file"),
    ("random_terrain", ["--runs", "100000"], "<= 10000"),
    ("random_terrain", ["--heights", "0.05:0.02"], "need 0 <= HMIN <= HMAX <= 0.5 m"),
    ("random_terrain", ["--heights", "0.02"], "expected HMIN:HMAX in metres"),
    ("roughness", ["--levels", "0.02:0.065,0.1:0.9"], "need 0 <= HMIN <= HMAX <= 0.5 m"),
    ("roughness", ["--controllers", "rw,pid"], "unknown controller 'pid'"),
    ("random_terrain", ["--controllers", "rw+inner"], "unknown controller 'rw+inner'"),
    ("falls", ["--controller", "rw+inner"], "invalid choice: 'rw+inner'"),
    ("attenuation", ["--sequences", "1000000"], "<= 100000"),
    ("attenuation", ["--steps", "0"], ">= 1"),
    ("attenuation", ["--lambda", "-0.01"], "> 0"),
    ("attenuation", ["--controllers", "rw+inner"], "unknown controller 'rw+inner'"),
    ("attenuation", ["--gain", "/nonexistent/gain.json"], "gain file not found"),
]


@pytest.mark.parametrize("name, extra, words", BOUNDS)
def test_counts_and_magnitudes_are_bounded(name, extra, words, inputs, capsys):
    main, argv = _argv(name, inputs, extra)
    code, out, err = _run(main, argv, capsys)
    _one_line_error(code, out, err)
    assert words in err
    # an option named at the start is named in argparse's form: "error: argument --X: ..."
    assert not re.search(r": error: --", err), err


def test_no_command_words_a_usage_error_its_own_way():
    """Every UsageError that names an option says "argument --X: ...", as argparse does."""
    import ast

    odd = []
    for path in sorted(p for pkg in ("robustwalk", "studies", "lmi", "poincare")
                       for p in (ROOT / pkg).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "UsageError"
                    and node.args):
                first = node.args[0]
                head = first.values[0] if isinstance(first, ast.JoinedStr) else first
                text = head.value if isinstance(head, ast.Constant) else ""
                if isinstance(text, str) and text.startswith("--"):
                    odd.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert odd == []


@pytest.mark.parametrize("maxiter", ["0", "5"])
def test_gait_optimize_refuses_a_budget_cobyla_cannot_start_with(maxiter, tmp_path, capsys):
    code, out, err = _run(gait_command.main, ["--optimize", "--maxiter", maxiter, "--out",
                                              str(tmp_path / "g.json")], capsys)
    _one_line_error(code, out, err)
    assert ">= 14" in err and not (tmp_path / "g.json").exists()


def test_a_profile_off_the_bounds_is_refused(tmp_path, capsys):
    profile = tmp_path / "p.json"
    profile.write_text(json.dumps([{"x": -5.0, "h": 1e9}]))
    code, out, err = _run(walk_command.main, ["--terrain", str(profile)], capsys)
    _one_line_error(code, out, err)
    assert "+/-100 m" in err


@pytest.mark.slow
def test_an_infeasible_map_is_called_infeasible(tmp_path, capsys):
    d = json.loads(example_system_path().read_text())
    d["A"] = (100.0 * np.array(d["A"])).tolist()
    unstable = tmp_path / "unstable.json"
    unstable.write_text(json.dumps(d))
    out_file = tmp_path / "design.json"
    code, out, err = _run(lmi_command.main, ["--system", str(unstable), "--nu", "5.14",
                                             "--json", str(out_file)], capsys)
    _one_line_error(code, out, err, expected_code=3)
    assert "is infeasible at nu = 5.14 deg" in err
    assert "verbose" not in err and "solver_error" not in err
    assert not out_file.exists()


def _help(main, capsys) -> str:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    return " ".join(capsys.readouterr().out.split())


def test_every_help_lists_the_exit_codes_and_the_defaults(capsys):
    helps = {name: _help(main, capsys) for name, (main, _) in COMMANDS.items()}
    for name, text in helps.items():
        assert "exit codes:" in text and "130 interrupted" in text, name
    assert "3 Theorem H.1 infeasible" in helps["lmi"]
    assert "--points POINTS log-spaced" in helps["tradeoff"]
    assert "(default: 30)" in helps["tradeoff"]
    assert "default: the map file's lambda" in helps["tradeoff"]
    for default in ("(default: 500)", "(default: 100)", "(default: 0)",
                    "(default: results/linear_verification)"):
        assert default in helps["linear_verification"], default
    assert "stepdown20" in helps["walk"] and "platform10_5" in helps["walk"]  # course names
    assert "rollout_ms: median wall time of one two-step rollout" in helps["bench"]


# --------------------------------------------------------------------------------------------
# --json on stdout is the only thing on stdout
# --------------------------------------------------------------------------------------------

def _check_figures(report, tmp_path):
    assert report["failed"] == []
    names = {Path(p).name for p in report["figures"]}
    for stem in ("fig_h5", "fig_h6", "fig_h7", "fig_h8", "fig_h9_1.5-5cm", "fig_h10_1.5-5cm",
                 "fig_h9_2-6.5cm", "fig_h10_2-6.5cm", "attenuation", "roughness", "design_flat",
                 "detailed_stepdown_7_5cm", "detailed_stepup_7cm", "falls"):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
    for p in report["figures"]:
        assert Path(p).stat().st_size > 1000
    # every figure is one or two paper columns wide at 300 dpi, and passes the layout rules
    import struct

    for p in (p for p in report["figures"] if p.endswith(".png")):
        with open(p, "rb") as fh:
            width_px = struct.unpack(">I", fh.read(24)[16:20])[0]
        assert width_px in (1050, 2148), p
    assert report["layout_defects"] == {}
    # the index shows every figure, each with its command and its quick note's source
    page = Path(report["index"]).read_text()
    for p in (p for p in report["figures"] if p.endswith(".png")):
        assert f'src="{Path(p).relative_to(report["out"]).as_posix()}"' in page
    assert page.count("<figure ") == len([p for p in report["figures"] if p.endswith(".png")])
    assert "python -m studies.random_terrain --runs 1 --seed 9000" in page


def _check_walk(report, _tmp):
    assert report["steps"] == 2 and len(report["modes"]) == 2 == len(report["torso_p2p_deg"])
    assert 0.0 not in report["torso_p2p_deg"]


def _check_bench(report, _tmp):
    assert report["design_model"]["realtime_factor"] > 0 and report["lmi_solve_ms"] > 0
    assert report["detailed_model"]["realtime_factor"] > 0
    assert report["rollout_ms"] > 0 and "rollout_ms_note" in report
    # a second interpreter finds every kernel in the cache the first run filled
    assert report["warm_start_s"] > 0 and report["warm_start"]["compiled_in_last"] == 0
    profile = report["detailed_model"]["profile"]
    assert profile["us_per_rhs"] > 0 and profile["rhs_per_simulated_s"] >= 4 * 8 * 1000
    assert 0.0 <= profile["outside_compiled_loop_share"] <= 1.0
    # every integrator at its own step; the exponential one evaluates far fewer right-hand sides
    by = report["detailed_model"]["integrators"]
    assert set(by) == {"rk4", "etdrk4"} and by["rk4"]["realtime_ratio_to_reference"] == 1.0
    assert by["rk4"]["evaluations_per_simulated_s"] >= 4 * 8 * 1000
    assert by["etdrk4"]["evaluations_per_simulated_s"] < 0.5 * by["rk4"][
        "evaluations_per_simulated_s"]


def _check_random_terrain(report, tmp_path):
    rw = report["controllers"]["rw"]
    assert rw["counts"]["runs"] == 1 and report["terrains"] == ["random:0"]
    assert (tmp_path / "out" / "runs.csv").read_text().count("\n") == 2  # header and one run
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["controllers"] == \
        report["controllers"]


def _check_falls(report, tmp_path):
    assert report["runs"] == 1 and report["model"] == "design"
    assert report["failures"] + report["completed"] == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "falls.pdf", "falls.png", "falls_steps.csv"]


def _check_attenuation(report, tmp_path):
    rw = report["controllers"]["rw"]
    assert report["sequences"] == 1 and report["steps"] == 1 and "runs" not in report
    assert rw["runs"] == 1 and rw["completed"] + rw["falls"] == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "attenuation.json", "attenuation.pdf", "attenuation.png", "runs.csv"]


def _check_roughness(report, _tmp):
    assert report["levels_m"] == [[0.015, 0.05], [0.02, 0.065]]
    assert set(report["curves"]) == {"rw", "rw-clamped"}
    for curve in report["curves"].values():
        assert [p["heights_m"] for p in curve] == report["levels_m"]
        assert all(p["counts"]["runs"] == 1 for p in curve)
    assert [len(p["pairs"]) for p in report["paired"]] == [1, 1]
    assert report["terrains"] == ["random:9000 .. random:9000",
                                  "random:9000:0.02:0.065 .. random:9000:0.02:0.065"]


def _check_landings(report, _tmp):
    assert report["runs"] == 1 and report["landings"] == len(report["walks"][0][2]) >= 1
    assert report["q_abs_min"] == min(report["walks"][0][2])
    assert report["below_q_early"] == sum(q < report["q_early"] for q in report["walks"][0][2])


def _check_blind_steps(report, _tmp):
    (w,) = report["walks"]
    assert w["terrain"] == "step:-0.06" and w["outcome"] in ("completed", "fell")
    assert w["mode_sequence"][0] == "RW" and report["completed"] == {
        "0.06": int(w["outcome"] == "completed")}


def _check_step_down_walks(report, _tmp):
    (w,) = report["walks"]
    assert (w["controller"], w["terrain"], w["factor"]) == ("rw", "course:stepdown20", 1)


def _check_recovery_walks(report, _tmp):
    assert [w["controller"] for w in report["walks"]] == ["rw", "rc"]
    assert all(w["riser_x"] == report["protocol_riser_x"] for w in report["walks"])
    assert report["walks"][1]["after_t1"]["mode"] == "RC"


CHECKS = {"attenuation": _check_attenuation, "landings": _check_landings,
          "blind_steps": _check_blind_steps, "step_down_walks": _check_step_down_walks,
          "recovery_walks": _check_recovery_walks, "roughness": _check_roughness,
          "figures": _check_figures, "walk": _check_walk, "bench": _check_bench,
          "random_terrain": _check_random_terrain, "falls": _check_falls}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in ("bench", "figures") else n for n in COMMANDS])
def test_json_on_stdout_parses(name, tmp_path, inputs, capsys):
    extra = ["--json"]
    if name in ("tradeoff", "linear_verification", "figures", "random_terrain", "falls",
                "attenuation", "roughness"):
        extra += ["--out", str(tmp_path / "out")]
    main, argv = _argv(name, inputs, extra)
    code, out, err = _run(main, argv, capsys)
    assert code == 0, err
    report = json.loads(out)
    assert isinstance(report, dict)
    CHECKS.get(name, lambda r, t: None)(report, tmp_path)


# --------------------------------------------------------------------------------------------
# the robot starts on the terrain under it
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("height", [0.05, -0.05])
@pytest.mark.parametrize("model", ["design", "detailed"])
def test_a_profile_off_zero_height_walks(model, height, tmp_path, capsys):
    profile = tmp_path / "p.json"
    profile.write_text(json.dumps([{"x": -5.0, "h": height}]))
    code, out, err = _run(walk_command.main, ["--model", model, "--terrain", str(profile),
                                              "--steps", "5", "--json", "--no-progress"], capsys)
    assert code == 0, err
    r = json.loads(out)
    assert r["outcome"] == "completed" and r["steps"] == 5, r


# --------------------------------------------------------------------------------------------
# Ctrl-C: one line, exit 130, no partial output
# --------------------------------------------------------------------------------------------

#: stderr lines that report progress, not errors: tqdm bars, the compile notice, the gait
#: optimiser's log, the figures command's list of sub-commands
PROGRESS = re.compile(r"\d+%\||compiling the numba kernels|^\s*newton \d|^opt iter|^\[figures\]")


def _interrupt(args: list[str], cwd: Path, ready: str, timeout: float = 120.0):
    """Start ``python -m args``, wait until stderr shows ``ready`` (the command is at work),
    send SIGINT, and return (exit code, stderr)."""
    proc = subprocess.Popen([sys.executable, "-m", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    err = b""
    os.set_blocking(proc.stderr.fileno(), False)
    deadline = time.monotonic() + timeout
    while ready.encode() not in err and proc.poll() is None and time.monotonic() < deadline:
        chunk = proc.stderr.read()
        err += chunk or b""
        time.sleep(0.05)
    assert proc.poll() is None, err.decode()
    # interrupted at work, not at whatever it did when the wait ran out
    assert ready.encode() in err, f"{ready!r} never appeared on stderr: {err.decode()}"
    os.set_blocking(proc.stderr.fileno(), True)
    proc.send_signal(signal.SIGINT)
    out, rest = proc.communicate(timeout=60)
    return proc.returncode, out.decode(), (err + (rest or b"")).decode()


INTERRUPTS = [
    ("walk", ["robustwalk.walk", "--model", "detailed", "--steps", "1000", "--json", "{d}/w.json",
              "--plot", "{d}/w.png"], "0/1000"),
    ("gait", ["robustwalk.gait", "--optimize", "--out", "{d}/g.json"], "newton 0"),
    ("tradeoff", ["studies.tradeoff", "--points", "1000", "--out", "{d}/to", "--json",
                  "{d}/t.json"], "gamma_min(nu)"),
    ("figures", ["studies.figures", "--quick", "--out", "{d}/figs", "--json", "{d}/f.json"],
     "[figures] appendix_h"),
    ("random_terrain", ["studies.random_terrain", "--runs", "1000", "--out", "{d}/rt", "--json",
                        "{d}/rt.json"], "0/1000"),
]


@pytest.mark.slow
@pytest.mark.parametrize("name, args, ready", INTERRUPTS)
def test_ctrl_c_is_one_line_exit_130_and_leaves_no_partial_file(name, args, ready, tmp_path):
    code, out, err = _interrupt([a.format(d=tmp_path) for a in args], ROOT, ready)
    lines = [seg for seg in re.split(r"[\r\n]", err) if seg.strip() and not PROGRESS.search(seg)]
    assert code == 130, err
    # one line: "interrupted", and in parentheses what was kept and what was not written
    assert "Traceback" not in err and re.fullmatch(
        rf"python -m {re.escape(args[0])}: interrupted( \(.+\))?", lines[-1]), err
    if name == "random_terrain":
        assert "runs.csv and summary.json not rebuilt" in lines[-1], err
    if name != "figures":  # whose sub-commands report on stderr what they finished
        assert len(lines) == 1, err
    assert out == ""
    left = [p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file()]
    partial = [p for p in left if p.name.startswith(".") or p.suffix == ".part"]
    assert partial == []
    if name != "figures":
        assert left == [], left
    else:  # figures keeps the group it finished before the interrupt
        assert {"fig_h5.png", "fig_h6.pdf"} <= {p.name for p in left}, left


# --------------------------------------------------------------------------------------------
# the first compilation is announced
# --------------------------------------------------------------------------------------------

def test_the_first_compilation_of_our_code_is_announced_once():
    import io

    import numba
    from numba.core import event

    from robustwalk import jitcache
    from robustwalk.bezier import bezier

    def probe(x):
        return x + 1

    probe.__module__ = "robustwalk.probe"  # ours, never cached (cache=False)
    stream = io.StringIO()
    listener = jitcache._notice_listener()(stream)
    with event.install_listener("numba:compile", listener):
        compiled = numba.njit(probe)
        assert compiled(1) == 2 and compiled(1.5) == 2.5  # two compilations
    assert stream.getvalue().count("\n") == 1
    assert stream.getvalue().startswith("compiling the numba kernels once for this installation")
    bezier(np.ones(6), 0.5)  # compiled or loaded, and so in the cache from now on
    assert not jitcache._first_compilation(bezier)
    assert not jitcache._first_compilation(numba.njit(lambda x: x))  # not ours


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("package, layer", [("robustwalk", "robustwalk.cli"), ("lmi", "lmi.cli"),
                                            ("studies", "robustwalk.cli")])
def test_ctrl_c_while_a_command_is_still_importing_is_one_line_exit_130(package, layer):
    """Before a command's run_cli takes SIGINT over, importing the command-line layer under
    ``python -m`` of one of our modules (``__main__.__spec__`` names it then) has installed a
    handler that says one line and exits 130; a program that imports it keeps Python's own
    Ctrl-C, and so does ``python -m`` of another package (a test runner)."""
    as_main = ("import importlib.machinery, os, signal, sys, time; "
               "sys.modules['__main__'].__spec__ = importlib.machinery.ModuleSpec('{name}', None); "
               f"import {layer}; ")
    code = (as_main.format(name=f"{package}.cmd")
            + "os.kill(os.getpid(), signal.SIGINT); time.sleep(30)")
    # a child of a shell's background job (nohup, `&`) starts with SIGINT ignored, and then
    # neither Python nor the layer installs a handler (as they should not): start it at default
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60, cwd=ROOT,
                          preexec_fn=_default_sigint)
    assert done.returncode == 130
    assert done.stderr.decode().strip().splitlines() == [f"python -m {package}.cmd: interrupted"]
    keeps = "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)"
    for program in (f"import signal, {layer}; {keeps}",
                    as_main.format(name="pytest.__main__") + keeps):
        plain = subprocess.run([sys.executable, "-c", program], capture_output=True, timeout=60,
                               cwd=ROOT, preexec_fn=_default_sigint)
        assert plain.stdout.decode().strip() == "True"
