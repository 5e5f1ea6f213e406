"""The ``marine-sim`` console script as a user runs it: a real subprocess."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from support.timing import slack

CLI = [str(Path(sys.executable).with_name("marine-sim"))]


def run(*args, check=True):
    """``marine-sim ARGS...``; with ``check`` a non-zero exit fails naming its stderr."""
    proc = subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=slack(120.0))
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}: {proc.stderr}")
    return proc
