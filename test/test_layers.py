"""The import graph reads bottom-up in layers: no cycle between the packages and top-level
modules of marine_sim (imports inside functions included), and nothing outside ros/ imports
it. Layers (docs/architecture.md): errors/schema/jit/plotting -> actuators -> core -> sensors,
frames, vehicle -> runtime -> adapters (ros, identification, backends, autopilot, campaign)
-> cli."""
import ast
from pathlib import Path

import marine_sim

PACKAGE = Path(marine_sim.__file__).parent

LAYERS = [
    {"errors", "schema", "jit", "plotting", "constants"},
    {"actuators"},
    {"core"},
    {"sensors", "frames", "vehicle"},
    {"runtime"},
    {"ros", "identification", "backends", "autopilot", "campaign"},
    {"cli"},
]


def unit_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "marine_sim" or len(parts) < 2:
        return None
    return parts[1]


def module_name(path: Path) -> str:
    return ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts) \
        .removesuffix(".__init__")


def imported_names(path: Path) -> list:
    """Every dotted name ``path`` imports (inside functions too): ``import a.b`` -> a.b;
    ``from a import b`` -> a and a.b (relative imports resolved)."""
    mod = module_name(path)
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                                + ([base] if base else []))
            out += [base] + [f"{base}.{a.name}" for a in node.names]
    return out


def import_graph() -> dict:
    graph: dict = {}
    for path in PACKAGE.rglob("*.py"):
        src = unit_of(module_name(path))
        if src is None:
            continue
        for t in imported_names(path):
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


def module_graph() -> dict:
    """marine_sim module -> the marine_sim modules it imports (imports inside functions
    included; ``from pkg import mod`` counts as importing ``pkg.mod``, not ``pkg``)."""
    paths = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict = {}
    for mod, path in paths.items():
        names = set(imported_names(path))
        for t in names:
            # `from pkg import mod` lists pkg too: that is the module, not the package
            if t in paths and t != mod and not any(n.startswith(t + ".") and n in paths
                                                   for n in names):
                graph.setdefault(mod, set()).add(t)
    return graph


def test_no_cycle_between_modules_inside_a_package():
    """Within a package too (two modules of one package importing each other)."""
    graph = module_graph()
    state: dict = {}
    cycles = []

    def visit(u, stack):
        state[u] = 1
        for v in sorted(graph.get(u, ())):
            # a package's __init__ re-exporting its modules is not a cycle with them
            if v == u.rsplit(".", 1)[0] or u == v.rsplit(".", 1)[0]:
                continue
            if state.get(v) == 1:
                cycles.append(" -> ".join(stack + [u, v]))
            elif v not in state:
                visit(v, stack + [u])
        state[u] = 2
    for u in sorted(graph):
        if u not in state:
            visit(u, [])
    assert cycles == []
