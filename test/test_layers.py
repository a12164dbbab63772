"""The package's layers (README, Layout): a module imports only its own layer and the layers below
it, and no two modules import each other, directly or round a longer loop. Imports inside functions
count: they are how a layer reaches upwards unseen."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "coroute_ros"

# bottom to top; a package may import any package of a lower layer
LAYERS = [
    {"storage", "problem"},  # crash-safe files; instances, vehicles, roads and the timing kernel (problem/rules.py)
    {"simulation", "maps", "bags"},  # plans and their simulator; real road maps; mission bags
    {"planners"},  # what every planner builds on: plan builder, contract, defaults, greedy-construct
    {"heuristics", "exact"},  # the bilevel heuristic and the searches; exact references
    {"learning"},  # the learned planner (its searches come from heuristics)
    {"methods"},  # the registry of every planning method
    {"mission", "viz"},  # the ROS-free mission logic; plots
    {"bench", "ros"},  # benchmarks; the rclpy nodes
    {"cli"},  # the coroute command
]
TOP = {"__main__"}


def package_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def module_imports() -> dict:
    """module -> the coroute_ros modules it imports (anywhere in its body)."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        here = name if rel.name == "__init__" else name.rsplit(".", 1)[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")[: len(here.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    is_module = (PACKAGE.parent / (sub.replace(".", "/") + ".py")).exists() or \
                        (PACKAGE.parent / sub.replace(".", "/")).is_dir()
                    targets.add(sub if is_module else target)
            elif isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
        graph[name] = {t for t in targets if t.startswith("coroute_ros.") and t != name}
    return graph


def test_every_package_has_a_layer():
    packages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    placed = set().union(*LAYERS)
    assert packages == placed, f"not placed: {packages - placed}; gone: {placed - packages}"


def test_no_module_imports_a_layer_above_its_own():
    level = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}
    upward = []
    for module, targets in module_imports().items():
        here = package_of(module)
        if here in TOP or here not in level:
            continue
        for t in targets:
            there = package_of(t)
            if there in level and level[there] > level[here]:
                upward.append(f"{module} -> {t}")
    assert not upward, "imports a layer above:\n" + "\n".join(sorted(upward))


def find_cycles(edges: dict) -> list:
    """Each loop of `edges` (module -> modules it imports) found by a depth-first search."""
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        stack.append(m)
        for t in sorted(edges.get(m, ())):
            if state.get(t) == "open":
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m, [])
    return cycles


def test_no_import_cycle():
    graph = module_imports()
    # a package's __init__ is part of every module under it: leave those edges out (they are not a loop)
    edges = {m: {t for t in ts if not m.startswith(t + ".")} for m, ts in graph.items()}
    cycles = find_cycles(edges)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_checker_finds_a_loop_of_three():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a -> b -> c -> a"]
    assert find_cycles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []


def test_the_checker_sees_a_function_level_import_upwards(tmp_path, monkeypatch):
    """The test can fail: an import inside a function of a low layer, reaching a high one, is found."""
    pkg = tmp_path / "coroute_ros"
    for name, text in {"problem/__init__.py": "", "problem/x.py": "def f():\n    from ..cli import main\n",
                       "cli/__init__.py": "", "cli/main.py": ""}.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    monkeypatch.setattr(__import__(__name__), "PACKAGE", pkg)
    assert module_imports()["coroute_ros.problem.x"] == {"coroute_ros.cli.main"}
