"""``python -m robustwalk.walk``: the SPEC contract (fields, exit codes, atomic outputs)."""

import json
import subprocess
import sys

import pytest

from robustwalk.walk import main

FIELDS = ("outcome", "failure", "steps", "distance", "mean_speed", "modes", "torso_p2p_deg")


def _run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_json_fields_and_exit_zero(capsys, tmp_path):
    code, out, err = _run(["--steps", "3", "--json", "--no-progress"], capsys)
    assert code == 0
    r = json.loads(out)
    for f in FIELDS:
        assert f in r
    assert r["outcome"] == "completed" and r["failure"] is None and r["steps"] == 3
    assert len(r["modes"]) >= 3 and set(r["modes"]) == {"RW"}
    assert len(r["torso_p2p_deg"]) >= 3
    assert 0.9 < r["mean_speed"] < 1.1
    assert r["distance"] == pytest.approx(r["mean_speed"] * r["duration"], rel=1e-9)


def test_json_to_file_and_plot(capsys, tmp_path):
    js, png = tmp_path / "w.json", tmp_path / "w.png"
    code, out, _ = _run(["--controller", "baseline", "--terrain", "step:0.01", "--steps", "4",
                         "--json", str(js), "--plot", str(png), "--no-progress"], capsys)
    assert code == 0 and out.strip() == ""
    r = json.loads(js.read_text())
    assert r["controller"] == "baseline" and r["steps"] == 4
    assert png.stat().st_size > 10_000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries


@pytest.mark.parametrize("args, needle", [
    (["--terrain", "bumpy"], "unknown terrain"),
    (["--terrain", "step:abc"], "step:H"),
    (["--terrain", "/nonexistent/course.json"], "not found"),
    (["--steps", "0"], "--steps"),
    (["--steps", "two"], "--steps"),
    (["--controller", "nope"], "unknown controller"),
    (["--model", "toy"], "unknown model"),
    (["--sensing", "magic"], "unknown sensing"),
    (["--controller", "rw+outer", "--gain", "/nonexistent/gain.json"], "not found"),
    (["--plot", "walk.txt"], "--plot"),
    (["--bogus"], "unrecognized"),
])
def test_bad_input_exits_2_with_one_line(capsys, args, needle):
    code, out, err = _run(args + ["--no-progress"], capsys)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]


def test_a_gain_is_refused_by_a_controller_without_an_outer_loop_and_read_once_by_one(
        capsys, tmp_path):
    """--gain goes with the outer-loop controllers only; for them the one reader of the design
    file (``controllers.outer_design.OuterDesign``) says what is wrong, in one line."""
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps({"K": [[0.1, 0.2]]}))
    code, _, err = _run(["--gain", str(ok), "--no-progress"], capsys)
    assert code == 2 and "gain not supported by controller rw" in err
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code, _, err = _run(["--controller", "rw+outer", "--gain", str(bad), "--no-progress"], capsys)
    assert code == 2 and "malformed" in err and err.count("\n") == 1
    nok = tmp_path / "nok.json"
    nok.write_text(json.dumps({"A": [[1]]}))
    code, _, err = _run(["--controller", "rw+outer", "--gain", str(nok), "--no-progress"], capsys)
    assert code == 2 and "'K' is missing" in err and err.count("\n") == 1


def test_terrain_profile_file(capsys, tmp_path):
    prof = tmp_path / "t.json"
    prof.write_text(json.dumps([{"x": 0.0, "h": 0.0}, {"x": 1.2, "h": -0.005}]))
    code, out, _ = _run(["--terrain", str(prof), "--steps", "5", "--json", "--no-progress"],
                        capsys)
    assert code == 0 and json.loads(out)["steps"] == 5


def test_help_exits_zero():
    p = subprocess.run([sys.executable, "-m", "robustwalk.walk", "--help"], capture_output=True,
                       text=True)
    assert p.returncode == 0 and "--terrain" in p.stdout


@pytest.mark.slow
def test_detailed_model_walks(capsys):
    code, out, _ = _run(["--model", "detailed", "--steps", "6", "--json", "--no-progress"], capsys)
    assert code == 0
    r = json.loads(out)
    assert r["outcome"] == "completed", r
    assert 0.7 < r["mean_speed"] < 1.3
