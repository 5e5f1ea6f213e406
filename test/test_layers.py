"""The import graph reads bottom-up in layers: no cycle between the packages and top-level
modules of marine_sim (imports inside functions included), and nothing outside ros/ imports
it. Layers (README "Layout"): errors/schema/jit -> actuators -> core -> sensors, frames,
vehicle_file, actuation -> pacing, runner -> adapters (ros, cli, identification, backends,
autopilot, campaign, ...)."""
import ast
from pathlib import Path

import marine_sim

PACKAGE = Path(marine_sim.__file__).parent

LAYERS = [
    {"errors", "schema", "jit", "cli_types", "plotting"},
    {"actuators"},
    {"core"},
    {"sensors", "frames", "vehicle_file", "actuation"},
    {"pacing", "runner", "robot_description"},
    {"ros", "cli", "allocate_cli", "identification", "backends", "autopilot", "benchmark",
     "campaign"},
]


def unit_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "marine_sim" or len(parts) < 2:
        return None
    return parts[1]


def import_graph() -> dict:
    graph: dict = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        mod = ".".join(rel.parts).removesuffix(".__init__")
        src = unit_of(mod)
        if src is None:
            continue
        pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                                    + ([base] if base else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            for t in targets:
                dst = unit_of(t)
                if dst is not None and dst != src and ((PACKAGE / dst).is_dir()
                                                       or (PACKAGE / f"{dst}.py").exists()):
                    graph.setdefault(src, set()).add(dst)
    return graph


def test_every_unit_has_a_layer():
    units = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"} | \
        {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert units - set().union(*LAYERS) == set()


def test_imports_only_go_down_the_layers():
    layer = {u: i for i, us in enumerate(LAYERS) for u in us}
    bad = [(a, b) for a, deps in import_graph().items() for b in deps if layer[b] > layer[a]]
    assert bad == []        # imports within a layer are allowed where they make no cycle


def test_no_cycle_and_only_ros_imports_ros():
    graph = import_graph()
    assert [u for u, deps in graph.items() if "ros" in deps and u != "ros"] == []
    state: dict = {}

    def visit(u, stack):
        state[u] = 1
        for v in graph.get(u, ()):
            assert state.get(v) != 1, f"import cycle: {' -> '.join(stack + [u, v])}"
            if v not in state:
                visit(v, stack + [u])
        state[u] = 2
    for u in list(graph):
        if u not in state:
            visit(u, [])
