"""Static gate for prior programs: an AST check run before any code is executed.

The gate is defence in depth only. It rejects the obvious escape routes (imports other than
numpy/math, dunder access, dynamic evaluation, numpy file I/O) so that a careless or hostile
program fails early with a readable list of reasons; the real sandbox is the isolated worker
process (:mod:`sb3_prodvi.sandbox.worker`).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field

from sb3_prodvi.hyperparams import SANDBOX

ALLOWED_MODULES = ("numpy", "math")
# numpy submodules a dynamics program may reasonably import
ALLOWED_NUMPY_SUBMODULES = ("linalg", "fft", "random", "polynomial")

# builtins that evaluate code, reach into namespaces or touch files/terminals
DENIED_BUILTINS = frozenset(
    {
        "getattr",
        "setattr",
        "delattr",
        "eval",
        "exec",
        "compile",
        "open",
        "globals",
        "locals",
        "vars",
        "input",
        "breakpoint",
        "help",
        "exit",
        "quit",
        "memoryview",
        "__import__",
        "__build_class__",
        "__loader__",
        "__spec__",
    }
)

# numpy's file I/O, pickling, foreign-function and build/test entry points whose names are
# unambiguous: denied as an attribute of ANY object (a module passed around as an argument)
_IO_ATTRIBUTES = {
    "loads",
    "savez",
    "savez_compressed",
    "savetxt",
    "loadtxt",
    "genfromtxt",
    "fromfile",
    "fromregex",
    "memmap",
    "open_memmap",
    "DataSource",
    "tofile",
    "dump",
    "dumps",
    "ctypeslib",
    "ctypes",
    "f2py",
    "distutils",
    "show_config",
    "show_runtime",
}

# attribute names denied on any object: frame/code introspection plus the I/O names above
DENIED_ATTRIBUTES = frozenset(
    {
        "gi_frame",
        "gi_code",
        "cr_frame",
        "cr_code",
        "ag_frame",
        "ag_code",
        "f_globals",
        "f_locals",
        "f_builtins",
        "f_back",
        "f_code",
        "tb_frame",
        "tb_next",
        "co_code",
        "func_globals",
        "mro",
    }
    | _IO_ATTRIBUTES
)

# further names denied in a numpy attribute chain (np.X, np.a.X, ...) and in `from numpy
# import X`; names starting with "_" are denied there too. Common words ("load", "save",
# "test") are judged only here, so that a program's own `self.load` stays legal.
DENIED_NUMPY_ATTRIBUTES = frozenset(_IO_ATTRIBUTES | {"load", "save", "lib", "testing", "core", "info", "os", "sys", "test"})


@dataclass
class GateResult:
    """Outcome of :func:`static_check`: ``ok`` and every reason the program was rejected."""

    ok: bool
    reasons: list[str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return self.ok

    def format(self) -> str:
        """One line when the program passes, else one line per reason."""
        if self.ok:
            return "static gate: passed"
        return "static gate: REJECTED\n" + "\n".join(f"  - {r}" for r in self.reasons)


def _is_dunder(name: str) -> bool:
    return len(name) > 4 and name.startswith("__") and name.endswith("__")


def _attribute_chain(node: ast.Attribute) -> tuple[ast.expr, list[str]]:
    """``a.b.c`` -> (Name a, ["b", "c"])."""
    attrs: list[str] = []
    cur: ast.expr = node
    while isinstance(cur, ast.Attribute):
        attrs.append(cur.attr)
        cur = cur.value
    return cur, attrs[::-1]


class _GateVisitor(ast.NodeVisitor):
    def __init__(self) -> None:
        self.reasons: list[str] = []
        # local names bound to numpy (or one of its submodules) by import statements
        self.numpy_aliases: set[str] = set()

    def reject(self, node: ast.AST, why: str) -> None:
        line = getattr(node, "lineno", "?")
        msg = f"line {line}: {why}"
        if msg not in self.reasons:
            self.reasons.append(msg)

    # --- imports -------------------------------------------------------------------------
    def _check_module(self, node: ast.AST, module: str) -> bool:
        parts = module.split(".")
        if parts[0] not in ALLOWED_MODULES:
            self.reject(node, f"import of '{module}' (only numpy and math may be imported)")
            return False
        if parts[0] == "math" and len(parts) > 1:
            self.reject(node, f"import of '{module}'")
            return False
        if parts[0] == "numpy" and len(parts) > 1 and (len(parts) > 2 or parts[1] not in ALLOWED_NUMPY_SUBMODULES):
            self.reject(
                node,
                f"import of '{module}' (allowed numpy submodules: {', '.join(ALLOWED_NUMPY_SUBMODULES)})",
            )
            return False
        return True

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            if self._check_module(node, alias.name) and alias.name.startswith("numpy"):
                # `import numpy.linalg` binds `numpy`; `import numpy.linalg as la` binds `la`
                self.numpy_aliases.add(alias.asname or alias.name.split(".")[0])
        self.generic_visit(node)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            self.reject(node, "relative import")
            return
        module = node.module or ""
        if not self._check_module(node, module):
            return
        for alias in node.names:
            if alias.name == "*":
                if module != "math":
                    self.reject(node, f"'from {module} import *'")
                continue
            if module.startswith("numpy"):
                if alias.name in DENIED_NUMPY_ATTRIBUTES or alias.name.startswith("_"):
                    self.reject(node, f"'from {module} import {alias.name}' (denied numpy name)")
                elif module == "numpy" and alias.name in ALLOWED_NUMPY_SUBMODULES:
                    self.numpy_aliases.add(alias.asname or alias.name)
            if _is_dunder(alias.name) or (alias.asname and _is_dunder(alias.asname)):
                self.reject(node, f"dunder name '{alias.name}' in import")

    # --- names and attributes --------------------------------------------------------------
    def visit_Name(self, node: ast.Name) -> None:
        # `if __name__ == "__main__":` blocks are common in model output and harmless: the
        # worker runs the program under another name
        if node.id == "__name__" and isinstance(node.ctx, ast.Load):
            return
        if _is_dunder(node.id):
            self.reject(node, f"dunder name '{node.id}'")
        elif node.id in DENIED_BUILTINS:
            self.reject(node, f"use of '{node.id}'")

    def visit_Attribute(self, node: ast.Attribute) -> None:
        root, attrs = _attribute_chain(node)
        for attr in attrs:
            if _is_dunder(attr):
                self.reject(node, f"dunder attribute '.{attr}'")
            elif attr in DENIED_ATTRIBUTES:
                self.reject(node, f"attribute '.{attr}'")
        if isinstance(root, ast.Name) and root.id in self.numpy_aliases:
            for attr in attrs:
                if attr in DENIED_NUMPY_ATTRIBUTES or attr.startswith("_"):
                    dotted = ".".join([root.id, *attrs])
                    self.reject(node, f"numpy attribute '{dotted}' (file I/O or internals)")
                    break
        # the chain's inner links are Attribute nodes already judged above; only its root
        # (a Name, Call, Subscript, ...) still needs visiting
        self.visit(root)

    def visit_arg(self, node: ast.arg) -> None:
        if _is_dunder(node.arg):
            self.reject(node, f"dunder parameter '{node.arg}'")
        self.generic_visit(node)

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        if _is_dunder(node.name) and node.name not in ("__init__", "__call__"):
            self.reject(node, f"dunder function '{node.name}'")
        self.generic_visit(node)

    visit_AsyncFunctionDef = visit_FunctionDef  # type: ignore[assignment]

    def visit_keyword(self, node: ast.keyword) -> None:
        if node.arg and _is_dunder(node.arg):
            self.reject(node, f"dunder keyword '{node.arg}'")
        self.generic_visit(node)


def _check_entry_point(tree: ast.Module) -> list[str]:
    """The module must define ``do_simulation(observation, action)`` at top level."""
    funcs = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "do_simulation"]
    if not funcs:
        methods = [
            f"{c.name}.do_simulation"
            for c in tree.body
            if isinstance(c, ast.ClassDef)
            for n in c.body
            if isinstance(n, ast.FunctionDef) and n.name == "do_simulation"
        ]
        if methods:
            return [
                f"do_simulation is a method ({methods[0]}); a module-level function "
                "do_simulation(observation, action) is required"
            ]
        return ["no module-level function do_simulation(observation, action)"]
    args = funcs[-1].args
    positional = len(args.posonlyargs) + len(args.args)
    required = positional - len(args.defaults)
    accepts_two = positional >= 2 or args.vararg is not None
    kw_required = any(d is None for d in args.kw_defaults)
    if required > 2 or not accepts_two or kw_required:
        return ["do_simulation must take exactly two positional parameters (observation, action)"]
    return []


def _follow_numpy_aliases(tree: ast.Module, aliases: set[str]) -> None:
    """Add names bound by plain assignment from a numpy alias (``m = np``) to ``aliases``."""
    assigns = [(n.value, n.targets) for n in ast.walk(tree) if isinstance(n, ast.Assign) and isinstance(n.value, ast.Name)]
    changed = True
    while changed:
        changed = False
        for value, targets in assigns:
            if value.id in aliases:
                for target in targets:
                    if isinstance(target, ast.Name) and target.id not in aliases:
                        aliases.add(target.id)
                        changed = True


def static_check(source: str, max_chars: int = SANDBOX.max_source_chars) -> GateResult:
    """Check a prior program's source without running it (a source over ``max_chars`` is not parsed).

    Passes when the source parses, defines a module-level ``do_simulation(observation,
    action)``, imports only ``numpy`` (any alias, a few submodules) and ``math``, and uses no
    dunder names/attributes, no dynamic-evaluation or namespace builtins and no numpy file
    I/O. Every reason found is reported, not just the first.
    """
    if not isinstance(source, str):
        return GateResult(False, [f"source must be str, got {type(source).__name__}"])
    if len(source) > max_chars:
        return GateResult(False, [f"source too long ({len(source)} > {max_chars} chars)"])
    try:
        tree = ast.parse(source, filename="<prior>")
    except SyntaxError as exc:
        return GateResult(False, [f"line {exc.lineno}: syntax error: {exc.msg}"])
    except (ValueError, RecursionError, MemoryError) as exc:
        return GateResult(False, [f"cannot parse: {type(exc).__name__}: {exc}"])
    visitor = _GateVisitor()
    try:
        # imports first, so aliases are known before attribute chains are judged
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                visitor.visit(node)
        _follow_numpy_aliases(tree, visitor.numpy_aliases)
        visitor.visit(tree)
    except RecursionError:
        return GateResult(False, ["program nested too deeply to check"])
    reasons = _check_entry_point(tree) + visitor.reasons
    return GateResult(not reasons, reasons)
