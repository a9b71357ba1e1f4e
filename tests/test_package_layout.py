"""The package's import structure (ARCHITECTURE.md): stages import one way, no circles, and the
first two stages work without torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import sb3_prodvi

PACKAGE = Path(sb3_prodvi.__file__).parent
STAGES = ("prior", "sandbox", "distill")  # each imports only the ones before it


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """sb3_prodvi modules ``name`` imports anywhere in its text (function-level imports too)."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".")[: len(name.split(".")) - node.level + is_package]
                base = ".".join([*anchor, *([base] if base else [])])
            # `from pkg import mod` imports the submodule; `from mod import name` the module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles_among_package_modules():
    graph = _graph()
    assert "sb3_prodvi.sandbox.pool" in graph and graph["sb3_prodvi.sandbox.check"]  # the walk sees them
    assert _cycles(graph) == []


def test_prior_stages_import_only_earlier_stages():
    graph = _graph()
    bad = []
    for module, targets in graph.items():
        parts = module.split(".")
        if len(parts) < 2 or parts[1] not in STAGES:
            continue
        stage = STAGES.index(parts[1])
        for t in targets:
            t_parts = t.split(".")
            if len(t_parts) > 1 and t_parts[1] in STAGES and STAGES.index(t_parts[1]) > stage:
                bad.append(f"{module} -> {t}")
    assert bad == []


def test_no_module_uses_a_bottom_of_file_reexport():
    offenders = [str(p) for p in PACKAGE.rglob("*.py") if "noqa: E402" in p.read_text(encoding="utf-8")]
    assert offenders == []


def test_prior_and_sandbox_import_without_torch():
    code = ("import sys, sb3_prodvi.prior, sb3_prodvi.sandbox, sb3_prodvi.prior.describe, "
            "sb3_prodvi.prior.generate, sb3_prodvi.prior.store, sb3_prodvi.sandbox.check; "
            "from sb3_prodvi.prior import PriorSandbox, check_prior, load_prior; "
            "print(sorted(m for m in sys.modules if m == 'torch' or m.startswith('torch.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_names_imported_from_prior_before_the_split_still_resolve():
    import sb3_prodvi.prior as prior
    from sb3_prodvi.distill import pretrain_from_prior
    from sb3_prodvi.sandbox import PriorSandbox, check_prior

    assert prior.PriorSandbox is PriorSandbox and prior.check_prior is check_prior
    assert prior.pretrain_from_prior is pretrain_from_prior is sb3_prodvi.pretrain_from_prior
    assert callable(sb3_prodvi.load_prior) and sb3_prodvi.load_prior is prior.load_prior
