"""The README and docs/ stand without the files the project was started from: they cite
documents by title and author, never a path a clone does not have."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# paths and names that exist only outside the repository
OUTSIDE = re.compile(r"\.\./shared|shared/seeds|seeds/0|reference/(sitl|protocols|vehicles|"
                     r"ros_conventions)\.md|\bseed 00\d\b|\bseed 000\b")


def test_readme_and_docs_point_at_no_file_a_clone_lacks():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    bad = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}" for p in pages
           for i, line in enumerate(p.read_text().splitlines(), 1) if OUTSIDE.search(line)]
    assert not bad, "\n".join(bad)


def test_the_readme_cites_the_lecture_notes_by_title_and_author():
    text = " ".join((ROOT / "README.md").read_text().split())
    assert 'G. Indiveri, "Modeling of Marine Vehicles for Robotic Applications"' in text
    assert '"Marine Systems & Robotics – Unit 02: AUV Modelling"' in text
