"""The package's import structure (ARCHITECTURE.md, "Rules worth keeping"), counting every edge:
``import`` lines anywhere (inside functions too), ``importlib.import_module("sb3_prodvi...")`` /
``__import__`` strings (relative ones, ``import_module("..sandbox", __package__)``, resolved
against the module's package; ``"sb3_prodvi" + ".sandbox"`` read as the constant it is), string
constants outside docstrings that name a package module, and public names of the root face
(``sb3_prodvi.pretrain_from_prior``, ``getattr(sb3_prodvi, name)``: an edge to the module the
root's ``_PUBLIC`` table maps the name to; a name that is not a constant, to every one of them).

The checker is a small set of pure functions over a package folder, so a test can run it on a
synthetic package (``tmp_path``) and see it report what it must report.
"""

from __future__ import annotations

import ast
import json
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


def face_of(package_dir: Path) -> dict[str, str]:
    """The root's public table (public name -> module), as the root builds it: its ``_PUBLIC``,
    algorithm names included (the root reads them from its registry at import time). Read in a
    fresh interpreter, so a synthetic ``pkg`` never meets this one's modules."""
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import importlib; "
            "face = getattr(importlib.import_module(sys.argv[2]), '_PUBLIC', {}); "
            "print(json.dumps({str(k): str(v) for k, v in dict(face).items()}))")
    out = subprocess.run([sys.executable, "-c", code, str(package_dir.parent), package_dir.name],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def _text(node: ast.AST, known: dict[str, str]) -> tuple[str, bool] | None:
    """The string an expression builds from constants, and whether it is complete (False: only
    a prefix, as of ``f"pkg.{x}"`` or ``"pkg." + x``). ``known`` gives names with a known value
    (``__name__``, ``__package__``). None when it does not start with a constant."""
    if isinstance(node, ast.Constant):
        return (node.value, True) if isinstance(node.value, str) else None
    if isinstance(node, ast.Name):
        return (known[node.id], True) if node.id in known else None
    if isinstance(node, ast.JoinedStr):
        text = ""
        for part in node.values:
            plain = not isinstance(part, ast.FormattedValue) or (part.conversion == -1 and part.format_spec is None)
            piece = _text(part.value if isinstance(part, ast.FormattedValue) else part, known) if plain else None
            if piece is None:
                return (text, False) if text else None
            text += piece[0]
            if not piece[1]:
                return text, False
        return text, True
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left = _text(node.left, known)
        if left is None or not left[1]:
            return left
        right = _text(node.right, known)
        return (left[0], False) if right is None else (left[0] + right[0], right[1])
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "join"
            and len(node.args) == 1 and isinstance(node.args[0], (ast.List, ast.Tuple))):
        sep = _text(node.func.value, known)
        parts = [_text(e, known) for e in node.args[0].elts]
        if sep and sep[1] and all(p and p[1] for p in parts):
            return sep[0].join(p[0] for p in parts), True
    return None


def _resolve(text: str, level: int, package: str) -> str:
    """``importlib``'s resolution of a relative name ``level`` packages up from ``package``."""
    base = package.rsplit(".", level - 1)[0] if level > 1 else package
    return f"{base}.{text}" if text else base


def _argument(node: ast.Call, position: int, keyword: str) -> ast.AST | None:
    if len(node.args) > position:
        return node.args[position]
    return next((k.value for k in node.keywords if k.arg == keyword), None)


def edges_of(name: str, path: Path, modules: dict[str, Path],
             face: dict[str, str] | None = None) -> dict[str, dict[str, str]]:
    """Edges out of module ``name``: ``{"import": ..., "string": ..., "face": ..., "third": ...}``,
    each ``{target: how}``.

    ``import`` are import statements anywhere in the file; ``string`` are import calls with a
    constant (or f-string / ``+``-prefix) module name, relative ones (``import_module("..x",
    __package__)``) resolved against the module's package, and non-docstring constants naming a
    module; ``face`` are public names reached through the root package (``face``: name ->
    module): ``pkg.Name`` on the root, ``getattr(pkg, "Name")``, ``from pkg import Name``, and
    ``getattr(pkg, <not a constant>)`` as every module of the face; ``third`` are top-level
    names of other libraries imported (statements and import calls).
    """
    face = face or {}
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]  # the module's __package__
    root = next(iter(modules)).split(".")[0]
    known = {"__name__": name, "__package__": package}
    found: dict[str, dict[str, str]] = {"import": {}, "string": {}, "face": {}, "third": {}}
    docstrings = _docstrings(tree)
    covered: set[int] = set()  # parts of an expression already read as a whole
    import_calls = {call: call for call in IMPORT_CALLS}  # name in this file -> the import call
    roots = set()  # names bound to the root package in this file
    nodes = list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.Import):
            roots |= {a.asname or root for a in node.names
                      if a.name.split(".")[0] == root and (a.asname is None or a.name == root)}
        elif isinstance(node, ast.ImportFrom) and node.module in ("importlib", None):
            import_calls.update({a.asname or a.name: a.name for a in node.names if a.name in IMPORT_CALLS})

    def import_call_target(node: ast.Call) -> tuple[str, bool] | None:
        """The module an import call names (or a prefix of it), relative names resolved."""
        call = import_calls[_call_name(node)]
        arg = _argument(node, 0, "name")
        text = _text(arg, known) if arg is not None else None
        if text is None:
            return None
        covered.update(id(n) for n in ast.walk(arg))
        if call == "import_module" and text[0].startswith("."):
            anchor = _argument(node, 1, "package")
            if anchor is not None:
                covered.update(id(n) for n in ast.walk(anchor))
            anchor = _text(anchor, known) if anchor is not None else None
            level = len(text[0]) - len(text[0].lstrip("."))
            # package missing or not a constant: most likely the module's own
            base = anchor[0] if anchor and anchor[1] else package
            return _resolve(text[0][level:], level, base), text[1]
        if call == "__import__":
            level = _argument(node, 4, "level")
            if isinstance(level, ast.Constant) and isinstance(level.value, int) and level.value > 0:
                return _resolve(text[0], level.value, package), text[1]
        return text

    for node in nodes:  # `p = importlib.import_module("pkg")` binds the root too
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                and _call_name(node.value) in import_calls and import_call_target(node.value) == (root, True)):
            roots |= {t.id for t in node.targets if isinstance(t, ast.Name)}

    def via_face(names, how: str) -> None:
        for public in names:
            if public in face:
                found["face"].setdefault(face[public], how)

    for node in nodes:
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
            if base == root:  # `from pkg import Name`: the face's __getattr__ (`*`: all of __all__)
                via_face(face if any(a.name == "*" for a in node.names) else [a.name for a in node.names],
                         f"{where}, from {root} import")
        elif isinstance(node, ast.Call) and _call_name(node) in import_calls:
            target = import_call_target(node)
            if target is not None:
                text, _ = target
                module = _named_module(text, modules)
                if module:
                    found["string"].setdefault(module, where)
                elif text.split(".")[0] != root:
                    found["third"].setdefault(text.split(".")[0], where)
            continue
        elif (isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("getattr", "hasattr")
              and len(node.args) >= 2 and isinstance(node.args[0], ast.Name) and node.args[0].id in roots):
            attr = _text(node.args[1], known)
            covered.update(id(n) for n in ast.walk(node.args[1]))
            if attr and attr[1]:
                via_face([attr[0]], f"{where}, {node.func.id}({node.args[0].id}, {attr[0]!r})")
            else:  # any public name: conservatively, every module of the face
                via_face(face, f"{where}, {node.func.id}({node.args[0].id}, <any name>)")
            continue
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in roots:
            if node.attr == "__getattr__":
                via_face(face, f"{where}, {node.value.id}.__getattr__")
            via_face([node.attr], f"{where}, {node.value.id}.{node.attr}")
            continue
        elif (isinstance(node, (ast.Constant, ast.BinOp, ast.JoinedStr, ast.Call)) and id(node) not in docstrings
              and id(node) not in covered):
            text = _text(node, known)
            if text is None or not text[0].startswith(f"{root}."):
                continue  # (its parts are still read on their own)
            covered.update(id(n) for n in ast.walk(node))  # read as a whole: not its parts again
            target = _named_module(text[0].strip(), modules)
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
    for kind in ("import", "string", "face"):
        found[kind].pop(name, None)
    return found


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")


def package_edges(package_dir: Path) -> dict[str, dict[str, dict[str, str]]]:
    modules, face = modules_of(package_dir), face_of(package_dir)
    return {name: edges_of(name, path, modules, face) for name, path in modules.items()}


def graph_of(edges: dict[str, dict[str, dict[str, str]]]) -> dict[str, set[str]]:
    """Module -> every package module it reaches by an import, a string or a public name of the
    root face. The root's lazy table is resolved only when a public name is used, never by
    ``import pkg`` (which modules do for ``__version__``), so its strings are not edges of the
    import graph: the use of a name is (``face`` edges, of the module that uses it)."""
    return {m: {*e["import"], *e["face"], *(e["string"] if part_of(m) != FACE else ())} for m, e in edges.items()}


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
        part, reached = part_of(m), {**e["face"], **e["import"], **e["string"]}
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


def test_the_checker_resolves_relative_import_strings_and_concatenations(tmp_path):
    pkg = _write_package(tmp_path, {
        "__init__.py": "",
        "prior/__init__.py": "",
        "prior/store.py": ("import importlib\n\n\ndef check():\n"
                           "    return importlib.import_module('..sandbox', __package__).check\n"),
        "prior/named.py": ("from importlib import import_module as load\n\n\ndef pool():\n"
                           "    return load('..sandbox.pool', package='pkg.prior')\n"),
        "prior/dunder.py": "def pool():\n    return __import__('sandbox.pool', globals(), None, ['x'], 2)\n",
        "prior/joined.py": ("import importlib\n\nWHERE = 'pkg' + '.distill' + '.pretrain'\n\n\ndef sandbox():\n"
                            "    return importlib.import_module('pkg' + '.sandbox')\n"),
        "prior/inside.py": ("import importlib\n\n\ndef describe():\n"
                            "    return importlib.import_module('.describe', __package__)\n"),
        "prior/describe.py": "",
        "sandbox/__init__.py": "",
        "sandbox/pool.py": "",
        "distill/__init__.py": "",
        "distill/pretrain.py": "",
    })
    edges = package_edges(pkg)
    assert edges["pkg.prior.store"]["string"] == {"pkg.sandbox": "store.py:5"}
    assert edges["pkg.prior.named"]["string"] == {"pkg.sandbox.pool": "named.py:5"}
    assert edges["pkg.prior.dunder"]["string"] == {"pkg.sandbox.pool": "dunder.py:2"}
    assert edges["pkg.prior.joined"]["string"] == {"pkg.distill.pretrain": "joined.py:3", "pkg.sandbox": "joined.py:7"}
    assert edges["pkg.prior.inside"]["string"] == {"pkg.prior.describe": "inside.py:5"}  # same part: allowed
    assert sorted(rule_violations(edges)["stages"]) == [
        "pkg.prior.dunder -> pkg.sandbox.pool (dunder.py:2)",
        "pkg.prior.joined -> pkg.distill.pretrain (joined.py:3)",
        "pkg.prior.joined -> pkg.sandbox (joined.py:7)",
        "pkg.prior.named -> pkg.sandbox.pool (named.py:5)",
        "pkg.prior.store -> pkg.sandbox (store.py:5)",
    ]


def test_the_checker_counts_public_names_reached_through_the_root_face(tmp_path):
    pkg = _write_package(tmp_path, {
        # like the real root: a lazy table whose algorithm names come from the registry
        "__init__.py": ("import importlib\nfrom pkg.registry import ALGORITHMS\n__version__ = '0'\n"
                        "_PUBLIC = {**{name: f'pkg.{family}' for name, family in ALGORITHMS},\n"
                        "           'pretrain_from_prior': 'pkg.distill', 'load_prior': 'pkg.prior.store'}\n\n\n"
                        "def __getattr__(name):\n"
                        "    return getattr(importlib.import_module(_PUBLIC[name]), name)\n"),
        "registry.py": "ALGORITHMS = (('ProDVITD3', 'td3'),)\n",
        "td3/__init__.py": "from pkg.common import spaces\nProDVITD3 = object\n",
        "distill/__init__.py": "from pkg.prior import store\n\n\ndef pretrain_from_prior():\n    pass\n",
        "prior/__init__.py": "",
        "prior/store.py": ("def load_prior():\n    pass\n\n\ndef distil():\n    import pkg\n"
                           "    return pkg.pretrain_from_prior\n"),
        "prior/version.py": "import pkg\n\nVERSION = pkg.__version__\n",  # not a public name: no edge
        "prior/relative.py": "def distil():\n    from .. import pretrain_from_prior\n    return pretrain_from_prior\n",
        "common/__init__.py": "",
        "common/spaces.py": ("import pkg as root\n\n\ndef algorithm(name):\n"
                             "    return getattr(root, name)\n"),
        "common/named.py": ("import importlib\n\n\ndef algo():\n"
                            "    return getattr(importlib.import_module('pkg'), 'x')\n"),
        "common/bound.py": ("import importlib\n\nROOT = importlib.import_module('pkg')\n\n\n"
                            "def algo():\n    return getattr(ROOT, 'ProDVITD3')\n"),
        "experiments/__init__.py": "",
        "experiments/train.py": ("from pkg import registry\n\n\ndef algorithm_class(i):\n    import pkg\n\n"
                                 "    return getattr(pkg, registry.ALGORITHMS[i][0])\n"),
    })
    assert face_of(pkg) == {"ProDVITD3": "pkg.td3", "pretrain_from_prior": "pkg.distill",
                            "load_prior": "pkg.prior.store"}
    edges = package_edges(pkg)
    assert edges["pkg.prior.store"]["face"] == {"pkg.distill": "store.py:7, pkg.pretrain_from_prior"}
    assert edges["pkg.prior.relative"]["face"] == {"pkg.distill": "relative.py:2, from pkg import"}
    assert edges["pkg.prior.version"]["face"] == {}
    # a name that is not a constant may be any public name: every module of the face
    assert set(edges["pkg.common.spaces"]["face"]) == {"pkg.td3", "pkg.distill", "pkg.prior.store"}
    assert edges["pkg.common.bound"]["face"] == {"pkg.td3": "bound.py:7, getattr(ROOT, 'ProDVITD3')"}
    assert set(edges["pkg.experiments.train"]["face"]) == {"pkg.td3", "pkg.distill", "pkg.prior.store"}
    bad = rule_violations(edges)
    assert sorted(bad["stages"]) == ["pkg.prior.relative -> pkg.distill (relative.py:2, from pkg import)",
                                     "pkg.prior.store -> pkg.distill (store.py:7, pkg.pretrain_from_prior)"]
    assert sorted(bad["common"]) == [
        "pkg.common.bound -> pkg.td3 (bound.py:7, getattr(ROOT, 'ProDVITD3'))",
        "pkg.common.spaces -> pkg.distill (spaces.py:5, getattr(root, <any name>))",
        "pkg.common.spaces -> pkg.prior.store (spaces.py:5, getattr(root, <any name>))",
        "pkg.common.spaces -> pkg.td3 (spaces.py:5, getattr(root, <any name>))",
    ]  # common.named asks for a name the face does not have: no edge
    assert not any("experiments" in v for vs in bad.values() for v in vs)  # a top layer may use every name
    found = cycles(graph_of(edges))  # the face's names close circles as imports do
    assert ["pkg.distill", "pkg.prior.store"] in found
    assert ["pkg.common.spaces", "pkg.td3"] in found
    # the first-stage module asks its caller for the distiller instead: the edge is gone
    (pkg / "prior" / "store.py").write_text("def load_prior():\n    pass\n\n\n"
                                            "def distil(pretrain):\n    return pretrain\n")
    assert package_edges(pkg)["pkg.prior.store"]["face"] == {}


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


def test_the_top_layers_use_of_the_root_face_is_seen_and_allowed(edges):
    from sb3_prodvi.registry import ALGORITHMS

    face = face_of(PACKAGE)  # the algorithm names the root builds from the registry are in it
    classes = {face[spec.public_name] for spec in ALGORITHMS}
    assert classes == {"sb3_prodvi.td3", "sb3_prodvi.sac", "sb3_prodvi.deep"}
    for user in ("sb3_prodvi.experiments.train", "sb3_prodvi.zoo"):  # getattr(sb3_prodvi, spec.public_name)
        assert classes <= set(edges[user]["face"]), edges[user]["face"]
    assert not any(user in v for vs in rule_violations(edges).values() for v in vs
                   for user in ("experiments.train", "sb3_prodvi.zoo"))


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
