"""The import-graph checker of tests/test_package_layout.py (see its docstring): pure functions over a
package folder, so a test can run them on the package or on a synthetic one."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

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
    return {
        id(n.body[0].value)
        for n in nodes
        if n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)
    }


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
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import importlib; "
        "face = getattr(importlib.import_module(sys.argv[2]), '_PUBLIC', {}); "
        "print(json.dumps({str(k): str(v) for k, v in dict(face).items()}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(package_dir.parent), package_dir.name], capture_output=True, text=True, check=True
    )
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
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "join"
        and len(node.args) == 1
        and isinstance(node.args[0], (ast.List, ast.Tuple))
    ):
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


def edges_of(name: str, path: Path, modules: dict[str, Path], face: dict[str, str] | None = None) -> dict[str, dict[str, str]]:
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
    return _EdgeScan(name, path, modules, face or {}).scan()


class _EdgeScan:
    """The state of one :func:`edges_of`: the parsed module, what is known of its names, and the
    edges found so far; one method per kind of node that can name a module."""

    def __init__(self, name: str, path: Path, modules: dict[str, Path], face: dict[str, str]) -> None:
        self.name, self.path, self.modules, self.face = name, path, modules, face
        self.tree = ast.parse(path.read_text(encoding="utf-8"))
        self.is_package = path.name == "__init__.py"
        self.package = name if self.is_package else name.rpartition(".")[0]  # the module's __package__
        self.root = next(iter(modules)).split(".")[0]
        self.known = {"__name__": name, "__package__": self.package}
        self.found: dict[str, dict[str, str]] = {"import": {}, "string": {}, "face": {}, "third": {}}
        self.docstrings = _docstrings(self.tree)
        self.covered: set[int] = set()  # parts of an expression already read as a whole
        self.import_calls = {call: call for call in IMPORT_CALLS}  # name in this file -> the import call
        self.roots: set[str] = set()  # names bound to the root package in this file
        self.nodes = list(ast.walk(self.tree))
        self._bind_imported_names()
        self._bind_assigned_roots()

    def _bind_imported_names(self) -> None:
        """``import pkg`` / ``import pkg as p`` bind the root; ``from importlib import ...`` the calls."""
        for node in self.nodes:
            if isinstance(node, ast.Import):
                self.roots |= {
                    a.asname or self.root
                    for a in node.names
                    if a.name.split(".")[0] == self.root and (a.asname is None or a.name == self.root)
                }
            elif isinstance(node, ast.ImportFrom) and node.module in ("importlib", None):
                self.import_calls.update({a.asname or a.name: a.name for a in node.names if a.name in IMPORT_CALLS})

    def _bind_assigned_roots(self) -> None:
        """``p = importlib.import_module("pkg")`` binds the root too."""
        for node in self.nodes:
            if (
                isinstance(node, ast.Assign)
                and isinstance(node.value, ast.Call)
                and _call_name(node.value) in self.import_calls
                and self.import_call_target(node.value) == (self.root, True)
            ):
                self.roots |= {t.id for t in node.targets if isinstance(t, ast.Name)}

    def import_call_target(self, node: ast.Call) -> tuple[str, bool] | None:
        """The module an import call names (or a prefix of it), relative names resolved."""
        call = self.import_calls[_call_name(node)]
        arg = _argument(node, 0, "name")
        text = _text(arg, self.known) if arg is not None else None
        if text is None:
            return None
        self.covered.update(id(n) for n in ast.walk(arg))
        if call == "import_module" and text[0].startswith("."):
            anchor_node = _argument(node, 1, "package")
            if anchor_node is not None:
                self.covered.update(id(n) for n in ast.walk(anchor_node))
            anchor = _text(anchor_node, self.known) if anchor_node is not None else None
            level = len(text[0]) - len(text[0].lstrip("."))
            # package missing or not a constant: most likely the module's own
            base = anchor[0] if anchor and anchor[1] else self.package
            return _resolve(text[0][level:], level, base), text[1]
        if call == "__import__":
            level_node = _argument(node, 4, "level")
            if isinstance(level_node, ast.Constant) and isinstance(level_node.value, int) and level_node.value > 0:
                return _resolve(text[0], level_node.value, self.package), text[1]
        return text

    def via_face(self, names, how: str) -> None:
        for public in names:
            if public in self.face:
                self.found["face"].setdefault(self.face[public], how)

    def scan(self) -> dict[str, dict[str, str]]:
        """Every node once, by kind; the module's own name is no edge of it."""
        for node in self.nodes:
            where = f"{self.path.name}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Import):
                self._record_imports([alias.name for alias in node.names], where)
            elif isinstance(node, ast.ImportFrom):
                self._record_imports(self._from_import_targets(node, where), where)
            elif isinstance(node, ast.Call) and _call_name(node) in self.import_calls:
                self._import_call(node, where)
            elif (
                isinstance(node, ast.Call)
                and getattr(node.func, "id", None) in ("getattr", "hasattr")
                and len(node.args) >= 2
                and isinstance(node.args[0], ast.Name)
                and node.args[0].id in self.roots
            ):
                self._getattr_on_root(node, where)
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in self.roots:
                if node.attr == "__getattr__":
                    self.via_face(self.face, f"{where}, {node.value.id}.__getattr__")
                self.via_face([node.attr], f"{where}, {node.value.id}.{node.attr}")
            elif (
                isinstance(node, (ast.Constant, ast.BinOp, ast.JoinedStr, ast.Call))
                and id(node) not in self.docstrings
                and id(node) not in self.covered
            ):
                self._module_string(node, where)
        for kind in ("import", "string", "face"):
            self.found[kind].pop(self.name, None)
        return self.found

    def _from_import_targets(self, node: ast.ImportFrom, where: str) -> list[str]:
        base = node.module or ""
        if node.level:
            anchor = self.name.split(".")[: len(self.name.split(".")) - node.level + self.is_package]
            base = ".".join([*anchor, *([base] if base else [])])
        # `from pkg import mod` imports the submodule; `from mod import name` the module
        targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in self.modules else base for a in node.names]
        if base == self.root:  # `from pkg import Name`: the face's __getattr__ (`*`: all of __all__)
            self.via_face(
                self.face if any(a.name == "*" for a in node.names) else [a.name for a in node.names],
                f"{where}, from {self.root} import",
            )
        return targets

    def _record_imports(self, targets: list[str], where: str) -> None:
        for t in targets:
            if t in self.modules:
                self.found["import"].setdefault(t, where)
            elif t.split(".")[0] != self.root:
                self.found["third"].setdefault(t.split(".")[0], where)

    def _import_call(self, node: ast.Call, where: str) -> None:
        target = self.import_call_target(node)
        if target is not None:
            text, _ = target
            module = _named_module(text, self.modules)
            if module:
                self.found["string"].setdefault(module, where)
            elif text.split(".")[0] != self.root:
                self.found["third"].setdefault(text.split(".")[0], where)

    def _getattr_on_root(self, node: ast.Call, where: str) -> None:
        func, obj = node.func, node.args[0]
        attr = _text(node.args[1], self.known)
        self.covered.update(id(n) for n in ast.walk(node.args[1]))
        how = f"{getattr(func, 'id', '')}({getattr(obj, 'id', '')}"
        if attr and attr[1]:
            self.via_face([attr[0]], f"{where}, {how}, {attr[0]!r})")
        else:  # any public name: conservatively, every module of the face
            self.via_face(self.face, f"{where}, {how}, <any name>)")

    def _module_string(self, node: ast.AST, where: str) -> None:
        text = _text(node, self.known)
        if text is None or not text[0].startswith(f"{self.root}."):
            return  # (its parts are still read on their own)
        self.covered.update(id(n) for n in ast.walk(node))  # read as a whole: not its parts again
        target = _named_module(text[0].strip(), self.modules)
        if target:
            self.found["string"].setdefault(target, where)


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
    return [
        f"{m} -> {t} ({how}, by string)"
        for m, e in edges.items()
        if part_of(m) != FACE
        for t, how in e["string"].items()
        if part_of(t) != part_of(m)
    ]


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
            bad["registry"] += [
                f"{m} -> {lib} ({how})"
                for lib, how in e["third"].items()
                if lib not in sys.stdlib_module_names and lib != "__future__"
            ]
    return bad


# --- the checker on synthetic packages ----------------------------------------------------------
