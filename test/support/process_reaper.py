"""The test run's mark: every process a test starts inherits MARINE_SIM_TEST_RUN (set here,
when conftest imports this module, before any test runs), so the run's reaper in conftest.py
finds what a test left behind."""
from __future__ import annotations

import os
import uuid

RUN_MARK = f"MARINE_SIM_TEST_RUN={uuid.uuid4().hex}"
os.environ["MARINE_SIM_TEST_RUN"] = RUN_MARK.split("=", 1)[1]


# Python's own helpers of this process (Dask's LocalCluster starts them): they end with it
OWN_HELPERS = ("multiprocessing.resource_tracker", "multiprocessing.forkserver")


def _parent(pid: str) -> int:
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[1])


def marked_processes() -> list:
    """(pid, command line) of every process carrying this run's mark, except this one and
    multiprocessing's helpers of this one (they exit when it does)."""
    out, mark = [], RUN_MARK.encode()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                if mark not in f.read().split(b"\0"):
                    continue
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode(errors="replace")
            if _parent(entry) == os.getpid() and any(h in cmd for h in OWN_HELPERS):
                continue
            out.append((int(entry), cmd))
        except OSError:                  # gone meanwhile, or not ours to read
            continue
    return out
