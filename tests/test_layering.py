"""The package's modules import each other without circles, lazy imports inside functions
included, so that each layer uses only the ones below it (docs/architecture.md)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "rewdecomp"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The rewdecomp modules ``path`` imports anywhere in its body."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                for a in node.names
            ]
        else:
            continue
        out |= {n for n in names if n in modules}
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in ROOT.rglob("*.py")}
    return {name: _imports(path, set(files)) - {name} for name, path in files.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_import_graph_has_no_circle():
    assert _cycle(_graph()) is None, " -> ".join(_cycle(_graph()))


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_lower_layers_do_not_import_higher_ones():
    graph = _graph()
    assert not {m for m in graph["rewdecomp.training.agent"] if m.startswith("rewdecomp.algos")}
    core = ("rewdecomp.decomposition", "rewdecomp.normalization", "rewdecomp.weights")
    for name in core:
        assert all(m in (*core, "rewdecomp.errors") for m in graph[name]), (name, graph[name])


def _aliases() -> set[str]:
    """The modules that keep the studies' former names working (each replaces itself in
    sys.modules by the moved module)."""
    found = {"rewdecomp.experiments"}
    for path in [*(ROOT / "control").glob("*.py"), *(ROOT / "experiments").glob("*.py")]:
        if "sys.modules[__name__] = _moved" in path.read_text():
            found.add(_module_name(path))
    return found


def test_the_library_does_not_import_the_studies():
    """The studies (rewdecomp.studies) build on the library; nothing in the library needs them
    but the command line (its `run` drives the AIDA harness) and the former names' aliases."""
    allowed = {"rewdecomp.cli", *_aliases()}
    assert "rewdecomp.control.challenges" in allowed and "rewdecomp.control.zmp" not in allowed
    for name, deps in _graph().items():
        if name.startswith("rewdecomp.studies") or name in allowed:
            continue
        assert not {d for d in deps if d.startswith("rewdecomp.studies")}, (name, deps)


def test_the_studies_use_no_private_name_of_the_library():
    for path in (ROOT / "studies").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rewdecomp"):
                if node.module.startswith("rewdecomp.studies"):
                    continue
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, (path.name, node.module, private)


def test_the_former_module_names_are_the_moved_modules():
    import importlib

    for old, new in (
        ("rewdecomp.control.challenges", "rewdecomp.studies.aida.challenges"),
        ("rewdecomp.control.selection", "rewdecomp.studies.aida.selection"),
        ("rewdecomp.experiments.grid", "rewdecomp.studies.mujoco_table.grid"),
    ):
        assert importlib.import_module(old) is importlib.import_module(new)
    import rewdecomp.experiments as former
    import rewdecomp.studies.mujoco_table as moved

    assert former.run_grid is moved.run_grid
