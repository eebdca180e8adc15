"""The ``auvblocks`` command: ``reproduce``, ``margins``, ``sweep``.

Each sub-command's options and body live next to the code they drive; this
module only dispatches.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..exceptions import AuvblocksError

#: sub-command -> (module, help). The module provides add_arguments(parser) and run(args).
COMMANDS = {
    "reproduce": (
        "auvblocks.report.reproduce",
        "run the paper's five scenarios; Tables 3-4, Figs 6-11",
    ),
    "margins": (
        "auvblocks.report.margins",
        "linear margin report at hover and flight operating points",
    ),
    "sweep": ("auvblocks.campaign.cli", "fault campaigns and Monte Carlo on an Executor"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auvblocks", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_)
        try:
            mod = importlib.import_module(module)
        except ImportError:  # a sub-command whose module is not written yet
            p.set_defaults(_module=None)
            continue
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args._module is None:
        parser.error(f"the {args.command!r} command is not available in this installation")
    try:
        return int(args._module.run(args) or 0)
    except AuvblocksError as exc:
        print(f"auvblocks {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
