"""Where a study's walks are kept, one home: one JSON record per walk under
``DIR/runs/MODEL/CONTROLLER/SEED.json`` (a rerun walks only what is missing or was stored under
another protocol) and the CSV table rebuilt from the records (``runs.csv``)."""

from __future__ import annotations

import csv
import hashlib
import io
import json
from pathlib import Path

from robustwalk.cli import make_output_dir, write_json


def run_path(out: Path, model: str, controller: str, terrain_seed: int) -> Path:
    return out / "runs" / model / controller / f"{terrain_seed}.json"


def load_run(path: Path, expected_protocol: dict, fields) -> dict | None:
    """A stored run, or None if it is missing, unreadable, of another protocol or lacks one
    of ``fields`` (then it is walked again)."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("protocol") != expected_protocol:
        return None
    if any(field not in record for field in fields):
        return None
    return record


def store_run(out: Path, record: dict) -> None:
    path = run_path(out, record["model"], record["controller"], record["terrain_seed"])
    make_output_dir(path.parent)
    write_json(path, record)


def runs_csv(records: list[dict], fields) -> str:
    """The table of ``records``, one row each, columns ``fields`` (None empty, floats by repr:
    every digit, so the table is the records)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(fields)
    for r in records:
        writer.writerow(["" if r[f] is None else (repr(r[f]) if isinstance(r[f], float) else r[f])
                         for f in fields])
    return buf.getvalue()


def gait_digest() -> str:
    """The first 16 hex digits of the sha256 of the stored gait (a stored run's protocol)."""
    from robustwalk.gait import GAIT_PATH

    return hashlib.sha256(Path(GAIT_PATH).read_bytes()).hexdigest()[:16]


def design_digest(gain=None) -> str:
    """The first 16 hex digits of the sha256 of a design file (default: the shipped one)."""
    from robustwalk.controllers.outer import DEFAULT_DESIGN

    return hashlib.sha256(Path(gain or DEFAULT_DESIGN).read_bytes()).hexdigest()[:16]


def reflex_digest() -> str:
    """The first 16 hex digits of the sha256 of the fsm's default reflex parameters (the
    Thetas of ``controllers.fsm.DEFAULT_THETAS`` and the schedules' heights): a stored fsm
    run's protocol, so a run walked with other Thetas is redone."""
    from robustwalk.controllers.fsm import (DEFAULT_THETAS, SCHEDULE_FROM, SCHEDULE_FULL,
                                            reflex_thetas)

    th = reflex_thetas(DEFAULT_THETAS)
    text = json.dumps({"set": DEFAULT_THETAS, "schedule": SCHEDULE_FULL[DEFAULT_THETAS],
                       "sd_schedule_from": SCHEDULE_FROM[DEFAULT_THETAS],
                       "thetas": {m: t.vector().tolist() for m, t in th.items()}},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
