"""``python -m robustwalk.design`` and the parallel backends (poincare.parallel).

Fast: the design model, 80 rollouts (a few seconds on one core), a temporary cache. The
arguments are chosen to give a map Theorem H.1 solves over the trade-off's range (see ARGS).
"""

from __future__ import annotations

import contextlib
import io
import json
import sys

import numpy as np
import pytest

import lmi.__main__ as lmi_command
import robustwalk.design as design_command
from poincare import parallel
from poincare.rollouts import Dataset, collect

#: the design's arguments besides --cache, --out and --json: 80 design-model rollouts (65
#: walk) give a stable 10-state map; from 40 (35 walk) the map's A is unstable (spectral
#: radius 1.4-1.6) and Theorem H.1 is infeasible at the trade-off's pilot nu of 1.14 deg. The
#: section is the variant's of 0.15 s without the landing: at the shipped 0.2 s the 65 design-
#: model rollouts give an unstable map (spectral radius 1.19) and Theorem H.1 is infeasible
ARGS = ["--nu", "5.14", "--model", "design", "--rollouts", "80", "--seed", "0", "--jobs", "1",
        "--no-progress", "--delay", "0.15", "--no-landing"]
#: SPEC's fields of the design JSON (dotted: nested)
SPEC_FIELDS = ("nu_deg", "gamma_min", "K", "A", "B", "Bw", "C", "sigma_w", "lambda",
               "fit.r2_holdout", "qlc.N")


def _get(d: dict, dotted: str):
    for part in dotted.split("."):
        d = d[part]
    return d


def _one_line_error(code, out, err, expected=2):
    assert code == expected, err
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert out == ""


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """One cold design run: its directory, cache, the design JSON (from --out) and the
    --json report written to stdout (capsys is per test: captured by hand)."""
    tmp = tmp_path_factory.mktemp("design")
    cache, out = tmp / "cache", tmp / "d.json"
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        code = design_command.main(ARGS + ["--cache", str(cache), "--out", str(out), "--json"])
    assert code == 0, err.getvalue()
    return {"dir": tmp, "cache": cache, "out": out, "stdout": buf.getvalue(),
            "record": json.loads(out.read_text())}


def test_the_json_has_specs_fields_and_the_pipelines_reports(first):
    rec = first["record"]
    assert json.loads(first["stdout"]) == rec  # --json -: one object, nothing else on stdout
    for key in SPEC_FIELDS:
        assert _get(rec, key) is not None, key
    assert rec["nu_deg"] == pytest.approx(5.14)
    assert rec["lambda"] == 0.05 and rec["sigma_w"] == pytest.approx(0.05 / np.sqrt(3))
    assert len(rec["qlc"]["N"]) == 2 and len(rec["K"]) == 2
    assert rec["verification"]["passed"] and rec["solver"]["status"] == "optimal"
    assert 0.0 < rec["fit"]["r2_holdout"] <= 1.0
    assert rec["fit"]["r2_holdout"] == rec["fit"]["r2_eta"]
    assert rec["fit"]["gait_eigenvalues"] and "dominant_relative_difference" in \
        rec["fit"]["dominant_vs_gait"]
    ro = rec["rollouts"]
    assert (ro["count"], ro["seed"], ro["model"]) == (80, 0, "design")
    assert ro["walked"] + ro["fell"] == 80 and sum(ro["fell_by_cause"].values()) == ro["fell"]
    assert ro["cache_hit"] is False and len(ro["cache_key"]) == 64 and ro["wall_s"] > 0
    assert rec["section"]["delay"] > 0 and len(rec["section"]["names"]) == 12
    assert {leg: len(x) for leg, x in rec["section"]["x_star"].items()} == {"left": 12,
                                                                            "right": 12}
    n = len(rec["A"])
    assert rec["projection_info"]["states"] == n and np.shape(rec["projection"]) == (n, 15)
    assert len(rec["K"][0]) == n
    assert rec["fit"]["validation_over_W"]["lambda"] == 0.05
    assert 0.0 < rec["fit"]["decay_check"]["eigenvalue"] < 1.0


def test_the_design_is_the_gain_file_rw_outer_reads(first):
    """The contract between the design command and the controller: the JSON it writes is
    what ``walk --controller rw+outer --gain FILE`` parses, with K acting on z = T xi."""
    from robustwalk.controllers.outer import parse_design

    rec = first["record"]
    d = parse_design(rec)
    assert d["K"].shape == (2, len(rec["A"])) and d["T"].shape == (len(rec["A"]), 15)
    assert d["delay"] == rec["section"]["delay"]
    np.testing.assert_array_equal(d["x_star"]["right"], rec["section"]["x_star"]["right"])
    assert d["nu"] == pytest.approx(np.radians(5.14))


def test_the_map_file_is_read_by_python_m_lmi(first, tmp_path, capsys):
    rec = first["record"]
    map_file = first["dir"] / "d.map.json"
    assert rec["map_file"] == str(map_file) and map_file.exists()
    out = tmp_path / "lmi.json"
    assert lmi_command.main(["--system", str(map_file), "--nu", "5.14", "--json", str(out)]) == 0
    capsys.readouterr()
    again = json.loads(out.read_text())
    assert again["gamma_min"] == pytest.approx(rec["gamma_min"], rel=1e-6)
    assert again["A"] == rec["A"] and again["C"] == rec["C"]
    assert sorted(p.name for p in first["dir"].iterdir()) == ["cache", "d.json", "d.map.json"]


def test_a_second_design_reuses_the_cache_and_simulates_nothing(first, tmp_path, monkeypatch,
                                                                 capsys):
    import poincare.rollouts as rollouts

    def no_simulation(*_a, **_k):
        raise AssertionError("the cached design simulated a rollout")

    for name in ("rollout", "simulate_rollout", "nominal_sections"):
        monkeypatch.setattr(rollouts, name, no_simulation)
    out = tmp_path / "again.json"
    assert design_command.main(ARGS + ["--cache", str(first["cache"]), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "read from the cache" in text and "verification passed: A + B N K Schur" in text
    assert "gamma_min = " in text and "(rad/s)/m" in text and "wall time" in text
    assert "field \"K\"" in text and "N = [" in text
    rec = json.loads(out.read_text())
    assert rec["rollouts"]["cache_hit"] is True
    assert rec["rollouts"]["cache_key"] == first["record"]["rollouts"]["cache_key"]
    assert rec["K"] == first["record"]["K"] and rec["gamma_min"] == first["record"]["gamma_min"]


def test_a_synthesis_failure_exits_3_and_writes_no_design(first, tmp_path, monkeypatch, capsys):
    import lmi.synthesis

    def infeasible(_sys, nu, *_a, **_k):
        raise lmi.synthesis.SynthesisError(nu, "infeasible")

    monkeypatch.setattr(lmi.synthesis, "design", infeasible)
    out = tmp_path / "d.json"
    code = design_command.main(ARGS + ["--cache", str(first["cache"]), "--out", str(out)])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err, expected=3)
    assert "infeasible at nu = 5.14 deg" in cap.err and "d.map.json" in cap.err
    # the map (a finished stage) is kept for python -m lmi; no design, no temporaries
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.map.json"]


def test_a_failed_verification_exits_3_with_the_json_written(first, tmp_path, monkeypatch,
                                                              capsys):
    import lmi.verify

    monkeypatch.setattr(lmi.verify, "verify_design", lambda rec: {
        "passed": False, "checks": ["schur_stable"], "schur_stable": False})
    out = tmp_path / "d.json"
    code = design_command.main(ARGS + ["--cache", str(first["cache"]), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "failed verification: schur_stable" in err
    assert json.loads(out.read_text())["verification"]["passed"] is False


def test_help_lists_options_and_exit_codes(capsys):
    with pytest.raises(SystemExit) as info:
        design_command.main(["--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for words in ("--nu DEG", "--backend {loky,dask,ray}", "--scheduler ADDRESS", "--cache DIR",
                  "(default: design.json)", "(default: 400)", "(default: 0.05)", "exit codes:",
                  "130 interrupted", "fails its verification"):
        assert words in text, words


@pytest.mark.parametrize("extra, words", [
    (["--nu", "-1"], "> 0"),
    (["--nu", "abc"], "expected a number"),
    (["--nu", "1e9"], "<= 180"),
    ([], "required: --nu"),
    (["--nu", "5", "--model", "rigid"], "invalid choice: 'rigid'"),
    (["--nu", "5", "--backend", "mpi"], "invalid choice: 'mpi'"),
    (["--nu", "5", "--scheduler", "tcp://127.0.0.1:1"], "dask backend only"),
    (["--nu", "5", "--jobs", "0"], "-1 (every core) or 1 to 256"),
    (["--nu", "5", "--rollouts", "0"], ">= 27"),
    # 10 rollouts give at most 7 training rows for (H.14)'s 19 unknowns per row: known before
    # any work, so bad input (exit 2), not a failed run after minutes of rollouts
    (["--nu", "5", "--rollouts", "10"], ">= 27"),
    (["--nu", "5", "--cache", "/nonexistent-robustwalk/x/y"], "does not exist"),
    (["--nu", "5", "--lambda", "-0.05"], "> 0"),
    (["--nu", "5", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_exits_2_in_one_line(extra, words, tmp_path, capsys):
    code = design_command.main(extra + ["--out", str(tmp_path / "d.json")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert words in cap.err
    assert list(tmp_path.iterdir()) == []


def test_ray_without_ray_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    monkeypatch.setitem(sys.modules, "ray.util", None)
    monkeypatch.setitem(sys.modules, "ray.util.joblib", None)
    code = design_command.main(["--nu", "5", "--backend", "ray", "--out",
                                str(tmp_path / "d.json")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert "needs ray" in cap.err and list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_exits_2(tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT", 1.0)
    code = design_command.main(["--nu", "5", "--backend", "dask", "--scheduler",
                                "tcp://127.0.0.1:1", "--model", "design", "--rollouts", "30",
                                "--cache", str(tmp_path / "cache"),
                                "--out", str(tmp_path / "d.json")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert "cannot reach the dask scheduler at tcp://127.0.0.1:1" in cap.err
    assert list(tmp_path.iterdir()) == []


def test_outputs_are_checked_before_any_work(tmp_path, capsys):
    (tmp_path / "d.map.json").mkdir()  # the map's name is taken by a directory
    code = design_command.main(["--nu", "5", "--out", str(tmp_path / "d.json")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert "d.map.json" in cap.err and "is a directory" in cap.err
    code = design_command.main(["--nu", "5", "--out", str(tmp_path / "d.json"), "--json",
                                str(tmp_path / "no" / "r.json")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert "does not exist" in cap.err


def test_the_backend_context_checks_first():
    with pytest.raises(parallel.BackendError, match="unknown backend"):
        with parallel.backend("mpi"):
            pass
    with parallel.backend("loky", n_jobs=3) as n_jobs:
        assert n_jobs == 3


def _same(a: Dataset, b: Dataset):
    for name in Dataset.ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.fell == b.fell and a.fallen == b.fallen and a.key == b.key


@pytest.mark.slow
def test_collect_gives_the_same_data_on_any_backend_and_any_jobs(tmp_path):
    """8 design-model rollouts (one of them slips) with loky at 1 and 2 jobs and on a dask
    LocalCluster on loopback (2 worker processes): the same rows, in the same order. Slow
    because each worker process loads the compiled kernels (about 5-15 s)."""
    pytest.importorskip("distributed")
    kw = dict(model="design", progress=False)
    serial = collect(8, 3, n_jobs=1, cache_dir=tmp_path / "serial", **kw)
    assert len(serial.xi_k) >= 4  # enough rows walked to compare
    _same(serial, collect(8, 3, n_jobs=2, cache_dir=tmp_path / "loky2", **kw))
    with parallel.backend("dask", n_jobs=2) as n_jobs:
        assert n_jobs == -1
        dask_data = collect(8, 3, n_jobs=n_jobs, cache_dir=tmp_path / "dask", **kw)
    _same(serial, dask_data)


def test_the_studies_default_to_the_shipped_design(first, tmp_path, monkeypatch, capsys):
    """tradeoff without --system sweeps the robot's map, linear_verification without --gain
    checks the robot's design, once ``robustwalk/data/outer_design{,.map}.json`` exist (here
    the fixture's files stand in for them); until then tradeoff says it uses lmi's example and
    linear_verification exits 2."""
    import studies.linear_verification as lv
    import studies.tradeoff as tradeoff

    map_file, design_file = first["dir"] / "d.map.json", first["out"]
    monkeypatch.setattr(tradeoff, "shipped_map", lambda: map_file)
    monkeypatch.setattr(lv, "shipped_design", lambda: design_file)
    assert tradeoff.main(["--points", "1", "--out", str(tmp_path / "to"), "--json"]) == 0
    to = json.loads(capsys.readouterr().out)
    assert to["system_file"] == str(map_file) and to["system_notice"] is None
    assert to["all_verified"]
    assert lv.main(["--runs", "20", "--out", str(tmp_path / "lv"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["gain_file"] == str(design_file)
    assert res["gamma"] == first["record"]["gamma_min"] and res["max_ratio_closed_loop"] > 0

    monkeypatch.setattr(tradeoff, "shipped_map", lambda: None)
    monkeypatch.setattr(lv, "shipped_design", lambda: None)
    path, notice = tradeoff.default_system()
    assert path.endswith("example_system.json") and "no robot map yet" in notice
    code = lv.main(["--runs", "20", "--out", str(tmp_path / "lv2")])
    cap = capsys.readouterr()
    _one_line_error(code, cap.out, cap.err)
    assert "no --gain given" in cap.err and not (tmp_path / "lv2").exists()


def test_the_shipped_design_is_theorem_h1_on_the_shipped_map_and_verified():
    """robustwalk/data/outer_design.json is `design --nu 5.14`'s output: its gain is Theorem
    H.1's on the map beside it (re-solved here), it passes the package's own verification,
    the fit meets held-out R^2(eta) >= 0.95, and rw+outer reads it."""
    from lmi.record import design_record
    from lmi.synthesis import design
    from lmi.system import load_system_and_disturbance
    from lmi.verify import verify_design
    from robustwalk.controllers.outer import DEFAULT_DESIGN, DEFAULT_MAP, parse_design

    rec = json.loads(DEFAULT_DESIGN.read_text())
    sys_, lam, sigma_w = load_system_and_disturbance(DEFAULT_MAP, None)
    assert lam == 0.05 and rec["nu_deg"] == pytest.approx(5.14)
    again = design(sys_, rec["nu_rad"], sigma_w)
    # a re-solve is held to its objective and its own verification, not to its iterate: at
    # gamma_min the certificate, and so K, need not be unique
    assert again.gamma_min == pytest.approx(rec["gamma_min"], rel=1e-5)
    assert verify_design(design_record(sys_, again, lam))["passed"]
    assert verify_design(rec)["passed"]
    assert rec["fit"]["r2_holdout"] >= 0.95 and rec["rollouts"]["model"] == "detailed"
    assert parse_design(rec)["K"].shape == (2, len(rec["A"]))


def test_the_minimum_rollout_count_is_the_fewest_whose_training_rows_fit_a_row():
    """(H.14) per row: xi (15), u (2), w (1) and a constant; the fit holds out 30 %."""
    from poincare.identify import HOLDOUT, MIN_ROLLOUTS
    from poincare.regression import split

    unknowns = 15 + 2 + 1 + 1
    assert len(split(MIN_ROLLOUTS, HOLDOUT, 0)[0]) >= unknowns
    assert len(split(MIN_ROLLOUTS - 1, HOLDOUT, 0)[0]) < unknowns


def test_the_compile_notice_is_armed_before_the_rollouts(tmp_path, monkeypatch, capsys):
    """The kernels compile in this process, before the workers start (``collect`` walks the
    nominal orbit first), so the notice must be armed here; with --no-progress it is not."""
    import poincare.identify as identify_module
    import robustwalk.jitcache as jitcache

    armed = []
    monkeypatch.setattr(jitcache, "announce_compilation", lambda: armed.append(True))

    def no_rollouts(*args, **kwargs):
        raise ValueError("stopped before any rollout")

    monkeypatch.setattr(identify_module, "identify", no_rollouts)
    args = ["--nu", "5", "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "d.json")]
    assert design_command.main(args) == 3 and armed == [True]
    assert design_command.main(args + ["--no-progress"]) == 3 and armed == [True]
    capsys.readouterr()


def test_the_solver_option_reaches_theorem_h1(first, tmp_path, capsys):
    """``--solver clarabel`` designs on the same map (the cached rollouts) with cvxpy's problem
    and Clarabel: the record names the solver, and gamma_min is the IPM's to the solvers'
    tolerance."""
    out = tmp_path / "c.json"
    code = design_command.main(ARGS + ["--cache", str(first["cache"]), "--out", str(out),
                                       "--solver", "clarabel", "--no-scs"])
    capsys.readouterr()
    assert code == 0
    rec = json.loads(out.read_text())
    assert rec["solver"]["name"] == "clarabel" and rec["verification"]["passed"]
    assert rec["gamma_min"] == pytest.approx(first["record"]["gamma_min"], rel=1e-5)
    assert rec["A"] == first["record"]["A"]  # the same map
