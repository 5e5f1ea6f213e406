"""How a parsed ``marine-sim`` command runs, and the ``python -m marine_sim.cli.<module>`` entry
of a module's own commands: one exit-code and error rule for both."""
from __future__ import annotations

import argparse
import sys
from typing import Callable

from marine_sim.errors import MarineSimError


def run_command(args: argparse.Namespace) -> int:
    """Run the parsed command (``args.func``): its exit code (None = 0). A
    :class:`~marine_sim.errors.MarineSimError` is one line on stderr, ``marine-sim COMMAND:
    error: ...``, and exit 2; a reader that closed the pipe (``marine-sim simulate uris |
    head``) ends the command quietly (0)."""
    try:
        return int(args.func(args) or 0)
    except MarineSimError as exc:
        print(f"marine-sim {args.subcommand}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


def module_main(register: Callable, prog: str, argv=None, command: str | None = None) -> int:
    """``python -m marine_sim.cli.<module>``: the commands ``register(sub)`` adds, parsed and
    run as ``marine-sim`` runs them (:func:`run_command`). ``command``: the module's one
    command, which the caller then does not name (``python -m marine_sim.cli.hil VEHICLE
    ...``); None: the caller names one of the module's commands first. ``argv`` None: the
    process's arguments."""
    parser = argparse.ArgumentParser(prog=prog)
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND")
    sub.required = True
    register(sub)
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_command(parser.parse_args(([command] if command else []) + argv))
