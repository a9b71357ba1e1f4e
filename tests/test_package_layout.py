"""The package's import structure (ARCHITECTURE.md, "Rules worth keeping"), counting every edge:
``import`` lines anywhere (inside functions too), ``importlib.import_module("sb3_prodvi...")`` /
``__import__`` strings, and string constants outside docstrings that name a package module.

The checker is a small set of pure functions over a package folder, so a test can run it on a
synthetic package (``tmp_path``) and see it report what it must report.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import sb3_prodvi

PACKAGE = Path(sb3_prodvi.__file__).parent
STAGES = ("prior", "sandbox", "distill")  # each imports only the ones before it
BELOW_COMMON = {"td3", "sac", "deep", "prior", "sandbox", "distill", "experiments", "envs"}
RUN_PROTOCOL_LIBS = {"ray", "rl_zoo3"}
PROTOCOL_PARTS = {"experiments", "zoo", "cli", "cli_experiments", "_cli_args"}  # the only ones that know them
FACE = "__init__"  # the root's lazy public table: the one allowed name -> module string map
IMPORT_CALLS = {"import_module", "__import__", "require"}  # require: sb3_prodvi._extras


def modules_of(package_dir: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under ``package_dir``."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = path.relative_to(package_dir.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def part_of(module: str) -> str:
    """The part a module belongs to: ``pkg.prior.store`` -> ``prior``; the root is ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else FACE


def _docstrings(tree: ast.AST) -> set[int]:
    nodes = [tree, *(n for n in ast.walk(tree) if isinstance(n, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)))]
    return {id(n.body[0].value) for n in nodes
            if n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}


def _named_module(text: str, modules: dict[str, Path]) -> str | None:
    """The longest package module that ``text`` names (``pkg.a.b``, ``pkg.a.b.Class``, ``pkg.a:f``,
    or the prefix ``pkg.a.`` of an f-string); the bare root name does not count."""
    candidate = text.split(":")[0].rstrip(".")
    while "." in candidate:
        if candidate in modules:
            return candidate
        candidate = candidate.rsplit(".", 1)[0]
    return None


def edges_of(name: str, path: Path, modules: dict[str, Path]) -> dict[str, dict[str, str]]:
    """Edges out of module ``name``: ``{"import": {target: how}, "string": {target: how}, "third": {lib: how}}``.

    ``import`` are import statements anywhere in the file; ``string`` are import calls with a
    constant (or f-string-prefix) module name and non-docstring constants naming a module;
    ``third`` are top-level names of other libraries imported (statements and import calls).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    root = next(iter(modules)).split(".")[0]
    found: dict[str, dict[str, str]] = {"import": {}, "string": {}, "third": {}}
    docstrings = _docstrings(tree)
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".")[: len(name.split(".")) - node.level + is_package]
                base = ".".join([*anchor, *([base] if base else [])])
            # `from pkg import mod` imports the submodule; `from mod import name` the module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        elif isinstance(node, ast.Call) and node.args and _call_name(node) in IMPORT_CALLS:
            arg = node.args[0]
            text = arg.value if isinstance(arg, ast.Constant) and isinstance(arg.value, str) else (
                arg.values[0].value if isinstance(arg, ast.JoinedStr) and arg.values
                and isinstance(arg.values[0], ast.Constant) else None)
            if text is not None:
                target = _named_module(text, modules)
                if target:
                    found["string"].setdefault(target, where)
                elif text.split(".")[0] != root:
                    found["third"].setdefault(text.split(".")[0], where)
            continue
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            target = _named_module(node.value.strip(), modules) if node.value.startswith(f"{root}.") else None
            if target:
                found["string"].setdefault(target, where)
            continue
        else:
            continue
        for t in targets:
            if t in modules:
                found["import"].setdefault(t, where)
            elif t.split(".")[0] != root:
                found["third"].setdefault(t.split(".")[0], where)
    for kind in ("import", "string"):
        found[kind].pop(name, None)
    return found


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")


def package_edges(package_dir: Path) -> dict[str, dict[str, dict[str, str]]]:
    modules = modules_of(package_dir)
    return {name: edges_of(name, path, modules) for name, path in modules.items()}


def graph_of(edges: dict[str, dict[str, dict[str, str]]]) -> dict[str, set[str]]:
    """Module -> every package module it reaches by an import or a string. The root face's lazy
    table is resolved only when a public name is used, never by ``import pkg`` (which modules do
    for ``__version__``), so its strings are not edges of the import graph."""
    return {m: {*e["import"], *(e["string"] if part_of(m) != FACE else ())} for m, e in edges.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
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
        for w in graph.get(v, ()):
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

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def string_imports_between_parts(edges) -> list[str]:
    """String references from one part to another (only the root face may hold such a map)."""
    return [f"{m} -> {t} ({how}, by string)" for m, e in edges.items() if part_of(m) != FACE
            for t, how in e["string"].items() if part_of(t) != part_of(m)]


def rule_violations(edges) -> dict[str, list[str]]:
    """Every rule of ARCHITECTURE.md that the import edges can break, with the offending edges."""
    bad: dict[str, list[str]] = {k: [] for k in ("stages", "common", "torch", "protocol libs", "registry")}
    for m, e in edges.items():
        part, reached = part_of(m), {**e["import"], **e["string"]}
        for t, how in reached.items():
            if part in STAGES and part_of(t) in STAGES and STAGES.index(part_of(t)) > STAGES.index(part):
                bad["stages"].append(f"{m} -> {t} ({how})")
            if part == "common" and part_of(t) in BELOW_COMMON:
                bad["common"].append(f"{m} -> {t} ({how})")
        for lib, how in e["third"].items():
            if part in ("prior", "sandbox") and lib == "torch":
                bad["torch"].append(f"{m} -> torch ({how})")
            if lib in RUN_PROTOCOL_LIBS and part not in PROTOCOL_PARTS:
                bad["protocol libs"].append(f"{m} -> {lib} ({how})")
        if part == "registry":
            allowed = {m.split(".")[0] + ".hyperparams"}
            bad["registry"] += [f"{m} -> {t} ({how})" for t, how in reached.items() if t not in allowed]
            bad["registry"] += [f"{m} -> {lib} ({how})" for lib, how in e["third"].items()
                                if lib not in sys.stdlib_module_names and lib != "__future__"]
    return bad


# --- the checker on synthetic packages ----------------------------------------------------------
def _write_package(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root / "pkg"


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_checker_sees_string_imports_and_lazy_imports_between_parts(tmp_path):
    pkg = _write_package(tmp_path, {
        "__init__.py": '"""Face: names pkg.sandbox.pool in a docstring, which does not count."""\n'
                       '_PUBLIC = {"Sandbox": "pkg.sandbox.pool"}\n',
        "prior/__init__.py": "",
        "prior/store.py": "from pkg.prior import repair\n",
        "prior/repair.py": ('"""Resolves pkg.sandbox at call time."""\nimport importlib\n\n\n'
                            "def check():\n    return importlib.import_module('pkg.sandbox').check_prior\n"),
        "prior/named.py": 'WHERE = "pkg.distill.pretrain"\n',
        "sandbox/__init__.py": "",
        "sandbox/pool.py": "def load():\n    from pkg.prior.store import load\n    return load\n",
        "distill/__init__.py": "",
        "distill/pretrain.py": "import torch\n",
        "common/__init__.py": "def make():\n    from pkg import envs\n    return envs\n",
        "envs.py": "import pkg.common\n",
        "registry.py": "import numpy\nfrom pkg import hyperparams\n",
        "hyperparams.py": "",
    })
    edges = package_edges(pkg)
    assert edges["pkg.prior.repair"]["string"] == {"pkg.sandbox": "repair.py:6"}
    assert "pkg.distill.pretrain" in edges["pkg.prior.named"]["string"]
    assert edges["pkg.sandbox.pool"]["import"] == {"pkg.prior.store": "pool.py:2"}  # inside a function
    assert sorted(string_imports_between_parts(edges)) == [
        "pkg.prior.named -> pkg.distill.pretrain (named.py:1, by string)",
        "pkg.prior.repair -> pkg.sandbox (repair.py:6, by string)",
    ]  # the root face's table is allowed, docstrings do not count
    found = cycles(graph_of(edges))
    assert ["pkg.common", "pkg.envs"] in found  # a lazy import closes this one
    bad = rule_violations(edges)
    assert "pkg.prior.repair -> pkg.sandbox (repair.py:6)" in bad["stages"]
    assert bad["common"] == ["pkg.common -> pkg.envs (__init__.py:2)"]
    assert bad["registry"] == ["pkg.registry -> numpy (registry.py:1)"]
    # with the repair check passed in by the caller, the hidden edge is gone
    (pkg / "prior" / "repair.py").write_text("def check(sandbox_check):\n    return sandbox_check\n")
    assert not package_edges(pkg)["pkg.prior.repair"]["string"]


# --- the package itself --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def edges() -> dict:
    found = package_edges(PACKAGE)
    assert found["sb3_prodvi.sandbox.check"]["import"] and "sb3_prodvi.sandbox.pool" in found  # the walk sees them
    return found


def test_no_import_cycles_counting_lazy_imports_and_strings(edges):
    assert cycles(graph_of(edges)) == []


def test_no_string_imports_between_parts(edges):
    assert string_imports_between_parts(edges) == []


def test_prior_stages_import_only_earlier_stages(edges):
    assert rule_violations(edges)["stages"] == []


def test_common_imports_nothing_from_the_layers_above(edges):
    assert rule_violations(edges)["common"] == []


def test_prior_and_sandbox_name_no_torch(edges):
    assert rule_violations(edges)["torch"] == []


def test_only_the_run_protocol_and_the_faces_know_ray_and_rl_zoo3(edges):
    assert rule_violations(edges)["protocol libs"] == []


def test_the_registry_imports_only_hyperparams_and_the_standard_library(edges):
    assert "sb3_prodvi.registry" in edges
    assert rule_violations(edges)["registry"] == []


def test_no_module_uses_a_bottom_of_file_reexport():
    offenders = [str(p) for p in PACKAGE.rglob("*.py") if "noqa: E402" in p.read_text(encoding="utf-8")]
    assert offenders == []


def _loaded_by(statement: str, prefixes: tuple[str, ...]) -> list[str]:
    code = (f"import sys; {statement}; "
            f"print(sorted(m for m in sys.modules if m.startswith({prefixes!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return eval(out.stdout)  # a list literal printed by our own code


def test_prior_and_sandbox_import_without_torch():
    statement = ("import sb3_prodvi.prior, sb3_prodvi.sandbox, sb3_prodvi.prior.describe, sb3_prodvi.prior.generate, "
                 "sb3_prodvi.prior.store, sb3_prodvi.prior.repair, sb3_prodvi.sandbox.check; "
                 "from sb3_prodvi.prior import load_prior")
    assert _loaded_by(statement, ("torch",)) == []


def test_importing_the_algorithm_loads_no_stage_module():
    stages = tuple(f"sb3_prodvi.{s}" for s in STAGES)
    assert _loaded_by("import sb3_prodvi.td3", stages) == []


def test_stage_one_does_not_answer_later_stages_names():
    import sb3_prodvi.prior as prior

    assert callable(prior.load_prior) and sb3_prodvi.load_prior is prior.load_prior
    with pytest.raises(AttributeError, match="no attribute 'PriorSandbox'"):
        prior.PriorSandbox  # noqa: B018 - the sandbox's names live in sb3_prodvi.sandbox only
