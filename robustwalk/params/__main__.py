"""``python -m robustwalk.params [--json [FILE]]``: every model parameter with unit and source."""

from __future__ import annotations

import dataclasses
import sys

from robustwalk.cli import add_json_argument, emit_json, make_parser, run_cli
from robustwalk.params import parameter_table


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m robustwalk.params",
                         "List every MABEL model parameter with unit and source.")
    add_json_argument(parser)

    def body(args) -> int:
        rows = parameter_table()
        if args.json is not None:
            emit_json({"parameters": [dataclasses.asdict(r) for r in rows]}, args.json)
        else:
            width = max(len(r.name) for r in rows)
            for r in rows:
                sys.stdout.write(f"{r.name:<{width}}  {r.value:>14.7g}  {r.unit:<20} {r.source}\n")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
