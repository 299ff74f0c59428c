"""docs/api.md's example runs as written: the API a researcher scripts is the one documented."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)
    assert len(blocks) == 1, "docs/api.md has one example"
    return blocks[0]


def test_the_api_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(_example(), "docs/api.md", "exec"), {"__name__": "api_example"})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("rw on the design model down a 3 cm step: completed, 4 steps, ")
    assert out[1].startswith("gamma_min at nu = 5.14 deg: 2.7187")
    assert "verified True" in out[2]
    assert re.fullmatch(r"rw fails on \d of 2 App\. H\.4 terrains \(Wilson 95 %: \d+-\d+ %\)"
                        r"(; [a-z ]+ \d(, [a-z ]+ \d)*)?", out[3]), out[3]


def test_every_name_the_api_table_gives_exists():
    """The table's functions and result types are importable under the names it gives."""
    import importlib

    text = (ROOT / "docs" / "api.md").read_text()
    names = set(re.findall(r"`((?:robustwalk|lmi|poincare|studies)(?:\.\w+)+)(?:\(|`)", text))
    assert len(names) >= 10
    for dotted in sorted(names):
        module, _, attr = dotted.rpartition(".")
        try:
            obj = importlib.import_module(dotted)
        except ModuleNotFoundError:
            obj = getattr(importlib.import_module(module), attr)
        assert obj is not None, dotted
