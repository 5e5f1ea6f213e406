"""The project stands without the files it was started from: its README, docs, code comments,
vehicle files and tests cite documents by title and author, never a path a clone does not have."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# paths and names that exist only outside the repository
OUTSIDE = re.compile(r"\.\./shared|shared/seeds|seeds/0|reference/(sitl|protocols|vehicles|"
                     r"ros_conventions)\.md|\bseed 00\d\b|\bseed 000\b")


TEXT = (".md", ".py", ".yaml", ".yml", ".sh", ".cfg", ".txt", ".xml", ".toml", "Makefile", "run")


def _tracked_text_files():
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
        files = [ROOT / f for f in out]
    except (OSError, subprocess.CalledProcessError):     # an exported tree without .git
        files = [p for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts
                 and ".git" not in p.parts]
    me = Path(__file__).resolve()
    return [p for p in files if p.name.endswith(TEXT) and p.resolve() != me and p.is_file()]


def test_no_tracked_file_points_at_a_file_a_clone_lacks():
    pages = _tracked_text_files()
    assert any(p.name == "README.md" for p in pages)
    bad = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}" for p in pages
           for i, line in enumerate(p.read_text().splitlines(), 1) if OUTSIDE.search(line)]
    assert not bad, "\n".join(bad)


def test_the_readme_cites_the_lecture_notes_by_title_and_author():
    text = " ".join((ROOT / "README.md").read_text().split())
    assert 'G. Indiveri, "Modeling of Marine Vehicles for Robotic Applications"' in text
    assert '"Marine Systems & Robotics – Unit 02: AUV Modelling"' in text
