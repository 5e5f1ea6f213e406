"""``make bench``: every published performance figure, each beside its baseline from the same
run, printed and written to docs/benchmarks.md (generated; the README quotes it).

    .venv/bin/python bench/report.py [--quick] [--out docs/benchmarks.md] [--only NAME ...]

Runs each benchmark below as its own process, one after the other (they would share the 2
cores otherwise), echoes its output and records it; each benchmark's first line is the machine
line (CPU model, cores, load average at its start, date: ``marine_sim.cli.bench.machine_line``,
the one helper every script prints). The baselines: the RK4 rows beside the numpy hull, the
node beside the ROS-free runner with the same parameters, each autopilot link beside a trivial
physics speaking its protocol (and the node beside ``marine-sim hil``), each sink beside a
pre-encoded send. A figure from a shared machine means little on its own: read the ratios, and
the load average beside them.
``--quick`` runs the short variants (about half the time; fewer samples, wider spread).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PY = sys.executable
MARINE_SIM = str(Path(PY).parent / "marine-sim")

# name, what it measures, command, extra arguments (full, quick)
BENCHES = [
    ("rk4", "RK4 steps/s per vehicle beside a textbook numpy hull; batched paths",
     [MARINE_SIM, "bench"], (["--seconds", "1"], ["--seconds", "0.4"])),
    ("ros", "ROS node real-time factor beside the ROS-free runner; step jitter; command latency",
     [PY, "bench/bench_ros.py"], (["--seconds", "30", "--repeats", "3"],
                                  ["--seconds", "20", "--repeats", "2"])),
    ("serialise", "the per-tick topics' CDR fast path beside rclpy's serialize_message and "
     "publish of the same messages",
     [PY, "bench/bench_ros_serialise.py"], ([], ["--quick"])),
    ("autopilot", "autopilot links' lockstep frames/s beside a trivial physics; node vs CLI",
     [PY, "bench/bench_autopilot.py"], (["--frames", "20000"], ["--frames", "8000"])),
    ("can", "CAN sinks: setpoints -> frame on the wire beside a pre-encoded send",
     [PY, "bench/bench_backends.py"], (["--writes", "1000"], ["--writes", "300"])),
    ("mavlink", "MAVLink sink: setpoints -> datagram at the peer beside a raw pymavlink send",
     [PY, "bench/bench_backends_mavlink.py"], ([], [])),
    ("faults", "what each sink puts on the wire on a fault, beside the bound it must keep",
     [PY, "bench/bench_backend_faults.py"], (["--repeats", "5"], ["--repeats", "2"])),
    ("sweep", "campaign samples/s: one process, batched, and a 2-worker LocalCluster",
     [PY, "bench/bench_sweep.py"], (["--samples", "40"], ["--samples", "20"])),
    ("campaign", "campaigns at scale: client memory and writes at 10^6 beside 10^4; round trip; "
     "every scenario beside the bare batch kernel",
     [PY, "bench/bench_campaign.py"], ([], ["--quick"])),
]


# the lines the README quotes (between its bench-figures markers), picked from each output
README_QUOTES = {
    "rk4": ("vehicle          states", "uris ", "inside the kernel", "one parameter set per vehicle"),
    "ros": ("real_time_factor 0   : node", "real_time_factor 1", "cmd_wrench -> odom"),
    "serialise": ("per simulated second", "at real_time_factor 60"),
    "autopilot": ("frames/s =",),
    "can": ("sink     write", "baseline send->wire  p50", "goal <= 1 ms"),
    "mavlink": ("rc_override", "motor_test", "->  peer", "-> peer"),
    "faults": ("bound", "DISARM acknowledged"),
    "sweep": ("batch kernel", "LocalCluster"),
    "campaign": ("round trip per task", "  1000000 ", "end to end"),
}
README_MARKERS = ("<!-- bench-figures -->", "<!-- /bench-figures -->")


def readme_quote(sections: list, commit: str) -> str:
    """The README's quoted figures: each section's machine line's date and load, then its
    picked lines verbatim (so the README cannot say what the bench did not print)."""
    out = [README_MARKERS[0],
           f"From `make bench` on code {commit} (the whole output, with the machine line of each "
           "section: [docs/benchmarks.md](docs/benchmarks.md)):", "", "```text"]
    for name, _what, _cmd, text, _code, _wall in sections:
        lines = text.splitlines()
        picked = [ln for ln in lines[1:] if any(k in ln for k in README_QUOTES.get(name, ()))]
        if lines and picked:
            out.append(f"[{name}] {lines[0].removeprefix('machine: ')}")
            out += picked
    out += ["```", README_MARKERS[1]]
    return "\n".join(out)


def update_readme(path: Path, quote: str) -> bool:
    """Replace the README's marked block with ``quote``; False when the markers are missing."""
    text = path.read_text()
    start = text.find(README_MARKERS[0])
    end = text.find(README_MARKERS[1])
    if start < 0:
        return False
    end = end + len(README_MARKERS[1]) if end > start else start + len(README_MARKERS[0])
    path.write_text(text[:start] + quote + text[end:])
    return True


def _commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%h %cd",
                              "--date=format:%Y-%m-%d %H:%M"], capture_output=True, text=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--",
                                "marine_sim", "bench"], capture_output=True, text=True,
                               timeout=10).stdout.strip()
        return out + (" + uncommitted changes" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_one(cmd: list[str]) -> tuple[str, int, float]:
    """Run ``cmd`` in the repository root, echoing its output; (output, exit code, wall s)."""
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, bufsize=1)
    lines = []
    for line in proc.stdout:
        if line.startswith(("[INFO] ", "[WARN] ")):   # the node's start-up log, not a figure
            continue
        sys.stdout.write(line)
        sys.stdout.flush()
        lines.append(line.rstrip("\n"))
    code = proc.wait()
    return "\n".join(lines), code, time.monotonic() - t0


def markdown(sections: list, quick: bool, commit: str) -> str:
    out = ["# Benchmarks", "",
           "Generated by `make bench` (`bench/report.py`" + (" --quick" if quick else "")
           + "); do not edit by hand. Each figure stands beside a baseline measured in the same "
           "run on the same machine; on a machine shared with other jobs only those ratios "
           "carry over, so each section gives the load average at its start.", "",
           f"Code: {commit}.", ""]
    for name, what, cmd, text, code, wall in sections:
        shown = " ".join(Path(c).name if c in (PY, MARINE_SIM) else c for c in cmd)
        out += [f"## {name}: {what}", "", f"`{shown}` ({wall:.0f} s"
                + (f", exit code {code}" if code else "") + ")", "",
                "```text", text, "```", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the short variants")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"),
                    help="Markdown file to write ('' = none)")
    ap.add_argument("--only", nargs="*", choices=[b[0] for b in BENCHES],
                    help="run these benchmarks only (the file then holds only them)")
    a = ap.parse_args(argv)
    commit = _commit()
    print(f"make bench: {commit}")
    sections, failed = [], 0
    for name, what, cmd, args in BENCHES:
        if a.only and name not in a.only:
            continue
        full = cmd + args[1 if a.quick else 0]
        print(f"\n== {name}: {what}", flush=True)
        text, code, wall = run_one(full)      # its first line: machine_line() at its start
        failed += code != 0
        sections.append((name, what, full, text, code, wall))
    if a.out:
        Path(a.out).write_text(markdown(sections, a.quick, commit) + "\n")
        print(f"\nwrote {a.out}")
        if not a.only and not a.quick and update_readme(ROOT / "README.md",
                                                        readme_quote(sections, commit)):
            print("quoted its figures in README.md")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
