"""Linear-map files, the example, and the command-line contract of lmi and the studies."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lmi.example import make_example_system
from lmi.system import MapFileError, example_system_path, from_dict, load_system

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True)


#: The example is made with a QR factorisation and an inverse of a well-conditioned 21 x 21
#: matrix (``lmi.example``); another BLAS changes their results in the last digits, by about
#: 1e-15 times the condition number (~1e2) relative to the entries. 1e-10 allows that a
#: thousandfold; any change to the generator (seed, block, scale) moves entries by 1e-3 or more.
EXAMPLE_RTOL, EXAMPLE_ATOL = 1e-10, 1e-12


def test_shipped_example_is_the_generated_one():
    shipped = json.loads(example_system_path().read_text())
    made = json.loads(json.dumps(make_example_system()))
    assert shipped.keys() == made.keys()
    for key, value in made.items():
        if key in ("A", "B", "Bw", "C", "lambda"):
            np.testing.assert_allclose(np.asarray(shipped[key], float), np.asarray(value, float),
                                       rtol=EXAMPLE_RTOL, atol=EXAMPLE_ATOL, err_msg=key)
        else:
            assert shipped[key] == value, key
    # the tolerance still sees a real change: another seed is far outside it
    other = make_example_system(seed=1)
    assert not np.allclose(np.asarray(shipped["A"]), np.asarray(other["A"]),
                           rtol=EXAMPLE_RTOL, atol=EXAMPLE_ATOL)
    s = load_system(example_system_path())
    assert (s.n, s.m, s.q, s.p) == (24, 2, 1, 1)
    assert s.disturbance_level() == (0.05, pytest.approx(0.05 / math.sqrt(3)))


@pytest.mark.parametrize("obj, words", [
    ({"A": [[1, 0], [0, 1]], "B": [[1], [1], [1]], "Bw": [1, 1], "C": [1, 1]}, "B has 3 rows"),
    ({"A": [[1, 2]], "B": [[1]], "Bw": [[1]], "C": [[1]]}, "square"),
    ({"A": [[1]], "B": [[1]], "Bw": [[1]]}, "lacks 'C'"),
    ({"A": [[float("nan")]], "B": [[1]], "Bw": [[1]], "C": [[1]]}, "non-finite"),
    ({"A": [[1]], "B": [[1]], "Bw": [[1]], "C": [[1]], "lambda": -1}, "lambda"),
    ({"A": [[1]], "B": [[1]], "Bw": [[1]], "C": [[1]], "D": [[1, 2]]}, "D must be 1x1"),
])
def test_bad_maps_are_rejected(obj, words):
    with pytest.raises(MapFileError, match=words):
        from_dict(obj)


def test_cli_bad_input_exits_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    shapes = tmp_path / "shapes.json"
    shapes.write_text(json.dumps({"A": [[1, 0], [0, 1]], "B": [[1]], "Bw": [[1], [1]], "C": [[1,
                                                                                              1]]}))
    for args in (["lmi", "--nu", "-1"], ["lmi", "--nu", "abc"], ["lmi", "--system", str(bad),
                                                                 "--nu", "5"],
                 ["lmi", "--system", str(tmp_path / "missing.json"), "--nu", "5"],
                 ["lmi", "--system", str(shapes), "--nu", "5"],
                 ["studies.tradeoff", "--system", str(bad)],
                 ["studies.linear_verification", "--gain", str(bad)],
                 ["studies.linear_verification", "--gain", str(shapes), "--runs", "3"]):
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert r.stdout == ""


def test_cli_infeasible_exits_3(tmp_path):
    f = tmp_path / "uncontrollable.json"
    f.write_text(json.dumps({"A": [[1.2, 0], [0, 0.5]], "B": [[0], [1]], "Bw": [[1], [1]],
                             "C": [[1, 1]], "lambda": 0.05}))
    out = tmp_path / "design.json"
    r = run("lmi", "--system", str(f), "--nu", "5", "--json", str(out))
    assert r.returncode == 3
    assert "nu = 5 deg" in r.stderr and "infeasible" in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == [f]


def test_help():
    for mod in ("lmi", "studies.tradeoff", "studies.linear_verification"):
        r = run(mod, "--help")
        assert r.returncode == 0 and "--json" in r.stdout


@pytest.mark.slow
def test_design_then_studies_end_to_end(tmp_path):
    """A small map through all three commands: design JSON, Fig. H.5, Figs. H.6-H.7."""
    rng = np.random.default_rng(8)
    n = 5
    A = rng.normal(size=(n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    sysf = tmp_path / "small.json"
    sysf.write_text(json.dumps({"A": A.tolist(), "B": rng.normal(size=(n, 2)).tolist(),
                                "Bw": rng.normal(size=(n, 1)).tolist(),
                                "C": rng.normal(size=(1, n)).tolist(), "lambda": 0.05}))
    gain = tmp_path / "gain.json"
    r = run("lmi", "--system", str(sysf), "--nu", "5.14", "--json", str(gain))
    assert r.returncode == 0, r.stderr
    d = json.loads(gain.read_text())
    for key in ("nu_deg", "gamma_min", "K", "A", "B", "Bw", "C", "sigma_w", "lambda"):
        assert key in d
    assert d["fit"]["r2_holdout"] is None and len(d["qlc"]["N"]) == 2
    assert d["solver"]["status"] == "optimal" and d["verification"]["passed"]
    assert d["solver"]["name"] == "ipm"
    r = run("lmi", "--system", str(sysf), "--nu", "5.14", "--solver", "clarabel", "--no-scs",
            "--json")
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    assert c["solver"]["name"] == "clarabel" and c["verification"]["passed"]
    assert c["gamma_min"] == pytest.approx(d["gamma_min"], rel=1e-5)
    r = run("lmi", "--nu", "5.14", "--solver", "gurobi")
    assert r.returncode == 2 and "invalid choice" in r.stderr

    r = run("studies.tradeoff", "--system", str(sysf), "--points", "4", "--jobs", "2",
            "--json", "--out", str(tmp_path / "to"))
    assert r.returncode == 0, r.stderr
    to = json.loads(r.stdout)
    g = [p["gamma_min"] for p in to["points"]]
    assert [round(p["nu_deg"], 3) for p in to["points"]][::3] == [0.114, 11.43]
    assert to["non_increasing"] and to["all_verified"] and g[-1] < g[0]
    for ext in ("png", "pdf", "csv"):
        assert (tmp_path / "to" / f"tradeoff.{ext}").stat().st_size > 0

    r = run("studies.linear_verification", "--gain", str(gain), "--runs", "50", "--json",
            "--out", str(tmp_path / "lv"))
    assert r.returncode == 0, r.stderr
    lv = json.loads(r.stdout)
    assert lv["gamma"] == d["gamma_min"] and lv["runs"] == 50
    assert lv["max_ratio_closed_loop"] > 0 and lv["max_ratio_open_loop"] > 0
    for name in ("fig_h6", "fig_h7"):
        for ext in ("png", "pdf"):
            assert (tmp_path / "lv" / f"{name}.{ext}").stat().st_size > 0


def _frames_called_from(module_name: str):
    """(a frame called from a function of a module named ``module_name``, an ordinary one)."""
    import sys

    seen = []

    def inner():
        seen.append(sys._getframe())

    scope = {"__name__": module_name, "inner": inner}
    exec("def caller():\n    inner()\n", scope)
    scope["caller"]()
    inner()
    return seen[0], seen[1]


def test_ctrl_c_waits_while_any_frame_on_the_stack_is_a_c_callback():
    """llvmlite's object-cache callback calls ctypes.string_at: a KeyboardInterrupt raised in
    that call is inside the C callback too, and would be printed as "Exception ignored" and
    lost. So a frame counts as unsafe when any frame under it belongs to a C callback, not only
    when it does itself; an ordinary frame is safe."""
    from lmi import cli
    from robustwalk.cli import COMPILED_CODE_CALLBACKS

    in_callback, ordinary = _frames_called_from("llvmlite.binding.executionengine")
    assert cli._unsafe_to_interrupt(in_callback, COMPILED_CODE_CALLBACKS)
    assert not cli._unsafe_to_interrupt(in_callback, ())   # lmi alone knows no compiler
    assert not cli._unsafe_to_interrupt(ordinary, COMPILED_CODE_CALLBACKS)


def test_ctrl_c_waits_while_tempfile_makes_the_temporary_file():
    """Inside ``tempfile.mkstemp`` the temporary file exists before the atomic writer knows
    its name: a KeyboardInterrupt raised there (at once, or deferred to the next call) would
    leave it behind, so a frame of ``tempfile`` is unsafe too; the writer's own frames are
    not (its cleanup runs there)."""
    from lmi import cli

    in_tempfile, ordinary = _frames_called_from("tempfile")
    assert cli._unsafe_to_interrupt(in_tempfile, ())
    assert not cli._unsafe_to_interrupt(ordinary, ())
