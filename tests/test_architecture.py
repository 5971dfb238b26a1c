"""The package's shape, as docs/architecture.md states it: layers that import only
downward, no import cycle (function-level imports included), no module over 400 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src" / "icub_aff_sim"
#: Lowest first: a module imports its own layer and those before it, never one after.
LAYERS = ("core", "config", "storage", "models", "sim", "vision", "learning", "analysis",
          "pipeline", "envs", "cli")
MAX_LINES = 400


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["icub_aff_sim", *parts])


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _layer(module: str) -> str | None:
    """The layer of a module (``icub_aff_sim.sim.trial`` -> ``sim``); None for the
    package's own __init__, the small public API that imports lazily, and its __main__
    (``python -m icub_aff_sim``: the command line)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] != "__main__" else None


def _resolve(module: str, node: ast.ImportFrom | ast.Import) -> list[str]:
    """The package modules an import statement of ``module`` loads."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = module.split(".")
        if MODULES[module].name != "__init__.py":
            base = base[:-1]
        if node.level:
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        # `from pkg import mod` loads pkg.mod when it is a module, else a name of pkg
        names = [f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target
                 for a in node.names]
    out = []
    for name in names:
        while name and name not in MODULES:
            name = name.rpartition(".")[0]
        if name.startswith("icub_aff_sim"):
            out.append(name)
    return out


def _imports() -> dict[str, set[str]]:
    graph = {}
    for module, path in MODULES.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import | ast.ImportFrom):
                deps.update(_resolve(module, node))
        # a package's __init__ is loaded with each of its modules: not an edge to follow
        graph[module] = {d for d in deps if d != module and d != "icub_aff_sim"}
    return graph


def test_every_module_belongs_to_a_layer():
    layers = {_layer(m) for m in MODULES} - {None}
    assert layers == set(LAYERS), layers ^ set(LAYERS)


def test_no_layer_imports_a_higher_one():
    wrong = []
    for module, deps in _imports().items():
        own = _layer(module)
        if own is None:
            continue
        for dep in deps:
            if LAYERS.index(_layer(dep)) > LAYERS.index(own):
                wrong.append(f"{module} imports {dep}")
    assert not wrong, "\n".join(sorted(wrong))


def test_no_import_cycle():
    graph = _imports()
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        for dep in sorted(graph[node]):
            if dep.endswith("__init__") or dep not in graph:
                continue
            if state.get(dep) == 1:
                cycles.append(" -> ".join([*stack[stack.index(dep):], dep]))
            elif dep not in state:
                visit(dep, [*stack, dep])
        state[node] = 2

    for module in graph:
        if module not in state:
            visit(module, [module])
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_stay_small(module):
    lines = MODULES[module].read_text().count("\n")
    assert lines <= MAX_LINES, f"{module}: {lines} lines (at most {MAX_LINES})"


def test_the_walk_sees_function_level_imports():
    """The checks above are only as good as the walk: it must find an import made inside
    a function, relative or absolute."""
    graph = _imports()
    cli = graph["icub_aff_sim.cli"] | {d for m, ds in graph.items()
                                         if m.startswith("icub_aff_sim.cli.") for d in ds}
    assert "icub_aff_sim.pipeline.reproduce" in cli


def test_the_architecture_page_lists_every_module():
    """docs/architecture.md is kept true: every module of a layer has its row there."""
    page = (SRC.parents[1] / "docs" / "architecture.md").read_text()
    missing = [str(p.relative_to(SRC)) for p in sorted(SRC.glob("*/*.py"))
               if p.name not in ("__init__.py", "__main__.py")
               and f"`{p.relative_to(SRC).as_posix()}`" not in page]
    assert not missing, f"not in docs/architecture.md: {missing}"


def test_the_public_api_resolves():
    """Every name `import icub_aff_sim` offers resolves to the object of its module (its
    lazy table names modules by their place in the layers)."""
    import importlib

    import icub_aff_sim

    for name, module in icub_aff_sim._LAZY.items():
        assert getattr(icub_aff_sim, name) is getattr(
            importlib.import_module(f"icub_aff_sim.{module}"), name), name
    assert set(icub_aff_sim.__all__) >= set(icub_aff_sim._LAZY)
