"""`python -m studies.figures` regenerates every figure as PNG and PDF."""

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_figures_quick(tmp_path):
    out = tmp_path / "figs"
    r = subprocess.run([sys.executable, "-m", "studies.figures", "--out", str(out), "--quick",
                        "--json", str(tmp_path / "figs.json")],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads((tmp_path / "figs.json").read_text())
    assert report["failed"] == []
    names = {p.split("/")[-1] for p in report["figures"]}
    for stem in ("tradeoff", "fig_h6", "fig_h7", "design_flat", "detailed_stepdown_7_5cm",
                 "detailed_stepup_7cm"):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
    for p in report["figures"]:
        assert (out / p.split(str(out) + "/")[-1]).stat().st_size > 1000


def test_figures_bad_flag_exits_2():
    r = subprocess.run([sys.executable, "-m", "studies.figures", "--bogus"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
