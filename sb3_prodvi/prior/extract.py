"""Extract the prior program from a model's raw response (docs/method.rst, 'Prior generation', item 3).

Rules, in order:

1. ``<think>...</think>`` blocks are removed (and everything before a lone ``</think>``,
   which some servers emit after stripping the opening tag).
2. Every fenced block is a candidate (a fence tagged ``python`` or ``py``, an untagged fence,
   any other tag); a last block that is never closed runs to the end of the text. A response
   without any fence is itself the one candidate.
3. A candidate qualifies when it parses (``ast.parse``), defines ``do_simulation`` (at module
   level or as a method of a class) and imports nothing but ``numpy`` and ``math``.
4. Of the qualifying candidates the **last** one is chosen: models put their final, combined
   program last and earlier blocks are drafts or per-step pieces.
5. Helper functions/constants the chosen block uses but does not define are taken from
   earlier qualifying-or-parsing blocks (models often write one block per analysis step and
   a last block that combines them), and a missing ``import numpy as np`` / ``import math``
   is added.
6. If ``do_simulation`` is only a method, a module-level ``do_simulation(observation, action)``
   is appended that calls it on one instance of the class; a module-level
   ``do_simulation(self, observation, action)`` gets a wrapper passing ``self=None``.
"""

from __future__ import annotations

import ast
import builtins
import re

ALLOWED_IMPORTS = frozenset({"numpy", "math"})
_FENCE = re.compile(r"^\s*(`{3,}|~{3,})\s*([\w.+-]*)[^\n]*$")


class ExtractionError(ValueError):
    """No usable ``do_simulation`` program in a response."""


def strip_think(text: str) -> str:
    """Remove reasoning sections (``<think>...</think>``) from a response."""
    text = re.sub(r"<think>.*?</think>", "", text, flags=re.DOTALL | re.IGNORECASE)
    if re.search(r"</think>", text, flags=re.IGNORECASE):
        text = re.split(r"</think>", text, flags=re.IGNORECASE)[-1]
    return text.strip()


def fenced_blocks(text: str) -> list[str]:
    """All fenced code blocks of ``text`` in order; an unterminated last block runs to the end."""
    blocks: list[str] = []
    current: list[str] | None = None
    opener = ""  # the fence that opened ``current``
    for line in text.splitlines():
        match = _FENCE.match(line)
        if current is None:
            if match:
                current, opener = [], match.group(1)
        elif (
            match
            and match.group(1)[0] == opener[0]
            and len(match.group(1)) >= len(opener)
            and not match.group(2)
            and line.strip() == match.group(1)
        ):
            blocks.append("\n".join(current))
            current = None
        else:
            current.append(line)
    if current is not None and any(line.strip() for line in current):
        blocks.append("\n".join(current))
    return blocks


def _parse(code: str) -> ast.Module | None:
    try:
        return ast.parse(code)
    except (SyntaxError, ValueError):
        return None


def _imports(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add("." if node.level else (node.module or "").split(".")[0])
    return names - {"__future__"}


def _defines_do_simulation(tree: ast.Module) -> str | None:
    """'module', 'module-self' (a stray ``self`` first argument), the class holding it, or None."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == "do_simulation":
            args = [a.arg for a in node.args.posonlyargs + node.args.args]
            return "module-self" if len(args) == 3 and args[0] == "self" else "module"
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and any(
            isinstance(n, ast.FunctionDef) and n.name == "do_simulation" for n in node.body
        ):
            return node.name
    return None


def _top_level_defs(tree: ast.Module) -> dict[str, ast.stmt]:
    """Module-level names bound by def/class/assignment/import, with the binding statement."""
    defs: dict[str, ast.stmt] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defs[node.name] = node
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                for name in ast.walk(target):
                    if isinstance(name, ast.Name):
                        defs[name.id] = node
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for alias in node.names:
                defs[(alias.asname or alias.name).split(".")[0]] = node
    return defs


def _loaded_names(tree: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}


def _complete(code: str, tree: ast.Module, earlier: list[ast.Module]) -> str:
    """Prepend missing helpers from earlier blocks and missing numpy/math imports."""
    prefix: list[str] = []
    have = set(_top_level_defs(tree))
    wanted = _loaded_names(tree) - have - set(dir(builtins))
    # resolve transitively, newest definition first, but keep the earlier blocks' order
    chosen: dict[str, ast.stmt] = {}
    pending = sorted(wanted)
    while pending:
        name = pending.pop()
        for block in reversed(earlier):
            node = _top_level_defs(block).get(name)
            if node is not None and name not in chosen:
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    break  # imports are handled below
                chosen[name] = node
                pending += sorted(_loaded_names(node) - have - set(chosen) - set(dir(builtins)))
                break
    seen_nodes: list[ast.stmt] = []
    for node in chosen.values():
        if not any(node is n for n in seen_nodes):
            seen_nodes.append(node)
    prefix += [ast.unparse(node) for node in seen_nodes]
    used = set(_loaded_names(tree))
    for node in seen_nodes:
        used |= _loaded_names(node)
    imports = []
    if "np" in used and "np" not in have:
        imports.append("import numpy as np")
    if "math" in used and "math" not in have:
        imports.append("import math")
    parts = imports + prefix + [code.strip("\n")]
    return "\n\n".join(parts) + "\n" if (imports or prefix) else code.strip("\n") + "\n"


def _module_wrapper(class_name: str) -> str:
    return (
        "\n\n# Added by sb3-prodvi: the model wrote do_simulation as a method; expose it at module level.\n"
        f"_PRODVI_ENV = {class_name}()\n\n\n"
        "def do_simulation(observation, action):\n"
        f'    """Next observation from {class_name}.do_simulation (one shared instance)."""\n'
        "    return _PRODVI_ENV.do_simulation(observation, action)\n"
    )


_SELF_WRAPPER = (
    "\n\n# Added by sb3-prodvi: do_simulation was written with a leading 'self'; call it without one.\n"
    "_prodvi_do_simulation_with_self = do_simulation\n\n\n"
    "def do_simulation(observation, action):\n"
    '    """Next observation from the module-level function written with a ``self`` argument."""\n'
    "    return _prodvi_do_simulation_with_self(None, observation, action)\n"
)


def extract_program(response: str) -> str:
    """The prior program in ``response`` (see the module docstring for the rules).

    Raises :class:`ExtractionError` saying why each candidate was rejected.
    """
    text = strip_think(response or "")
    candidates = fenced_blocks(text) or [text]
    parsed: list[ast.Module] = []
    reasons, chosen = [], None
    for i, code in enumerate(candidates):
        tree = _parse(code)
        if tree is None:
            reasons.append(f"block {i + 1}: does not parse")
            continue
        holder = _defines_do_simulation(tree)
        bad = sorted(_imports(tree) - ALLOWED_IMPORTS)
        if holder is None:
            reasons.append(f"block {i + 1}: does not define do_simulation")
        elif bad:
            reasons.append(f"block {i + 1}: imports {', '.join(bad)} (only numpy and math are allowed)")
        else:
            chosen = (code, tree, holder, list(parsed))
        parsed.append(tree)
    if chosen is None:
        detail = "; ".join(reasons) if reasons else "empty response"
        raise ExtractionError(f"no usable do_simulation program in the response ({detail})")
    code, tree, holder, earlier = chosen
    earlier = [t for t in earlier if not (_imports(t) - ALLOWED_IMPORTS)]
    program = _complete(code, tree, earlier)
    if holder == "module-self":
        program += _SELF_WRAPPER
    elif holder != "module":
        program += _module_wrapper(holder)
    if _parse(program) is None:  # defensive: the assembled program must still parse
        raise ExtractionError("assembled program does not parse")
    return program
