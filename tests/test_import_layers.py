"""The library's imports form no cycle, counting the imports inside functions too: a cycle hidden
by a function-level import is still a cycle (ARCHITECTURE.md, "Inside `analysis`")."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("analysis", "doe", "dem_core", "seedcal")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            if "cli" in parts:   # the command line sits on top and imports each command lazily
                continue
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = p
    return out


def _edges(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the first-party modules it imports anywhere in it (not under TYPE_CHECKING)."""
    graph = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        typing_only = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                typing_only.update(id(n) for n in ast.walk(node))
        targets = set()
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            targets.update(n for n in names if n in modules and n != name)
        graph[name] = targets
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a path (first module repeated at the end), or None."""
    state: dict[str, int] = {}   # 1: on the current path, 2: done
    path: list[str] = []

    def visit(v):
        state[v] = 1
        path.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return path[path.index(w):] + [w]
            if w not in state:
                found = visit(w)
                if found:
                    return found
        path.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


def test_the_library_has_no_import_cycle():
    modules = _modules()
    assert "analysis.calibration.workflow" in modules and "analysis.report.writer" in modules   # the walk found the tree
    cycle = _cycle(_edges(modules))
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_hidden_cycle():
    # the check itself can fail: a cycle closed by one edge (as a function-level import would) is found
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


# subpackage -> the first-party packages its modules may import (ARCHITECTURE.md, "Inside
# `analysis`"): the statistics know nothing of the evaluators, calibration or reports, and the
# evaluators nothing of calibration or reports
_MAY_IMPORT = {
    "analysis.stats": ("analysis.stats", "doe", "seedcal"),
    "analysis.evaluators": ("analysis.evaluators", "analysis.stats", "analysis.parameters",
                            "analysis.study", "analysis.reproduce", "analysis.audit",
                            "doe", "dem_core", "seedcal"),
}


def _layer_breaches(graph: dict[str, set[str]], allowed: dict[str, tuple[str, ...]]) -> list[str]:
    def within(name, prefix):
        return name == prefix or name.startswith(prefix + ".")
    out = []
    for mod, targets in graph.items():
        for pkg, ok in allowed.items():
            if within(mod, pkg):
                out += [f"{mod} -> {t}" for t in sorted(targets) if not any(within(t, o) for o in ok)]
    return out


def test_statistics_and_evaluators_import_nothing_above_them():
    graph = _edges(_modules())
    assert any(m.startswith("analysis.stats.") for m in graph)   # the walk found the subpackage
    assert _layer_breaches(graph, _MAY_IMPORT) == []


def test_the_layer_check_finds_an_upward_import():
    graph = {"analysis.stats.rsm": {"analysis.report.writer"}, "analysis.report.writer": {"analysis.stats.rsm"}}
    assert _layer_breaches(graph, _MAY_IMPORT) == ["analysis.stats.rsm -> analysis.report.writer"]
