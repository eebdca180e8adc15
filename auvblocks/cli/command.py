"""The ``auvblocks`` command: ``reproduce``, ``margins``, ``sweep``, ``simulate``, ``detection``.

Each sub-command's options and body live next to the code they drive; this
module only dispatches. The help text is plain text (:data:`DESCRIPTION`,
:data:`EXAMPLES`), not this docstring.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import textwrap

from .. import __version__
from ..exceptions import AuvblocksError

__all__ = ["COMMANDS", "DESCRIPTION", "EXAMPLES", "build_parser", "main"]

#: sub-command -> (module, help). The module provides add_arguments(parser) and run(args),
#: and optionally DESCRIPTION, plain text that the sub-command's --help prints first.
COMMANDS = {
    "reproduce": (
        "auvblocks.report.reproduce",
        "run the paper's five scenarios; Tables 3-4, Figs 6-11",
    ),
    "margins": (
        "auvblocks.report.margins_cli",
        "linear margin report at hover and flight operating points",
    ),
    "sweep": ("auvblocks.campaign.cli", "fault campaigns and Monte Carlo on an Executor"),
    "simulate": (
        "auvblocks.cli.simulate",
        "one run: time series, metrics.json and a scope plot",
    ),
    "detection": (
        "auvblocks.campaign.detection",
        "detection metrics and ROC of a campaign folder",
    ),
}

#: The top-level help's description (plain text: argparse prints it as is).
DESCRIPTION = (
    "The fault-tolerant, saturation-aware AUV controller of Macatangay et al. (2023) "
    "as python-control block diagrams: reproduce the paper, report linear margins, "
    "run fault campaigns, simulate one scenario, measure a campaign's fault detection."
)

#: One example per sub-command, printed after the top-level help.
EXAMPLES = {
    "reproduce": "auvblocks reproduce --out out",
    "margins": "auvblocks margins --speed 0 --speed 1 --out out/margins",
    "sweep": (
        "auvblocks sweep --fault aft --fault-time 10:150:10 --controller proposed --out out/sweep"
    ),
    "simulate": (
        "auvblocks simulate --controller baseline --fault loss:aft@50 --duration 100 --out out/run"
    ),
    "detection": "auvblocks detection out/sweep --window 2 --by controller",
}


def _epilog() -> str:
    width = max(len(name) for name in EXAMPLES)
    lines = [f"  {name:<{width}}  {example}" for name, example in EXAMPLES.items()]
    return (
        "examples:\n" + "\n".join(lines) + "\n\nauvblocks COMMAND --help lists a command's options."
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``auvblocks`` argument parser, with every sub-command's options.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="auvblocks",
        description=textwrap.fill(DESCRIPTION, 79),
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"auvblocks {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    subparsers = {}
    for name, (module, help_) in COMMANDS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(
            name,
            help=help_,
            description=getattr(mod, "DESCRIPTION", None),
            epilog=f"example:\n  {EXAMPLES[name]}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
        subparsers[name] = p
    parser.set_defaults(_subparsers=subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``auvblocks`` command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0, or 2 after an :class:`AuvblocksError` or an ``OSError``
        (reported as one line on stderr).

    Notes
    -----
    Every command checks its output folder (``--out``) can be created and written
    before it does any work (after checking its other arguments, so a bad option
    leaves no folder behind).
    """
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # the sub-command's usage and name, not the top level's
        args._subparsers[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return int(args._module.run(args) or 0)
    except (AuvblocksError, OSError) as exc:
        message = " ".join(str(exc).split())
        print(f"auvblocks {args.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
