"""The README's performance figures are quoted from `make bench`'s own output: every line of
its bench-figures block is a line of the generated docs/benchmarks.md of the same code."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_figures_are_lines_of_the_generated_benchmarks():
    readme = (ROOT / "README.md").read_text()
    start, end = "<!-- bench-figures -->", "<!-- /bench-figures -->"
    assert start in readme and end in readme
    block = readme[readme.index(start):readme.index(end)]
    bench = (ROOT / "docs" / "benchmarks.md").read_text()
    code = bench.split("Code: ", 1)[1].split(".\n", 1)[0]
    assert f"on code {code} " in block, "README quotes another run than docs/benchmarks.md"
    body = block.split("```text\n", 1)[1].split("```", 1)[0].splitlines()
    assert body, "no figures quoted"
    lines = set(bench.splitlines())
    for line in body:
        if line.startswith("["):                  # [section] + that section's machine line
            assert "machine: " + line.split("] ", 1)[1] in lines, line
        else:
            assert line in lines, line
