"""The docs: they build with warnings as errors, every Python example in them and in the README runs,
and every citation of the docs in the package names a section that exists."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NOT_RUN = "# not run:"  # first line of an example that is shown but not executed, followed by the reason

_RST_BLOCK = re.compile(
    r"^(?P<indent>[ \t]*)\.\. code-block:: python[ \t]*\n(?:(?P=indent)[ \t]+:.*\n)*[ \t]*\n"
    r"(?P<body>(?:(?:(?P=indent)[ \t]+.*)?\n)+)",
    re.MULTILINE,
)
_MD_BLOCK = re.compile(r"^```python[ \t]*\n(?P<body>.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)


def python_examples(path: Path) -> list[tuple[int, str]]:
    """The ``.. code-block:: python`` (reST) or fenced ``python`` (Markdown) examples of ``path``:
    (line number, dedented code)."""
    text = path.read_text(encoding="utf-8")
    pattern = _MD_BLOCK if path.suffix == ".md" else _RST_BLOCK
    return [
        (text.count("\n", 0, m.start()) + 1, textwrap.dedent(m.group("body")).strip() + "\n") for m in pattern.finditer(text)
    ]


def _all_examples() -> list[tuple[str, str]]:
    sources = [ROOT / "README.md", *sorted(DOCS.glob("*.rst")), *sorted(DOCS.glob("*.md"))]
    return [(f"{path.relative_to(ROOT)}:{line}", code) for path in sources for line, code in python_examples(path)]


EXAMPLES = _all_examples()


def test_examples_are_found(tmp_path: Path):
    """The extraction finds the examples (a broken pattern would make every example test vanish)."""
    assert len(EXAMPLES) >= 10, [name for name, _ in EXAMPLES]
    assert any(name.startswith("README.md:") for name, _ in EXAMPLES)
    sample = "Title\n=====\n\n.. code-block:: python\n\n   x = 1\n\n   y = x\n\nafter\n"
    page = tmp_path / "page.rst"
    page.write_text(sample, encoding="utf-8")
    assert python_examples(page) == [(4, "x = 1\n\ny = x\n")]


@pytest.mark.parametrize(("name", "code"), EXAMPLES, ids=[name for name, _ in EXAMPLES])
def test_example_runs(name: str, code: str, tmp_path: Path):
    """Each example runs as it is written, in a fresh interpreter in an empty folder, with the
    shipped priors only and a fresh distillation cache (the examples' budgets are tiny)."""
    if code.startswith(NOT_RUN):
        reason = code.splitlines()[0][len(NOT_RUN) :].strip()
        assert reason, f"{name}: an example that is not run must say why after {NOT_RUN!r}"
        pytest.skip(f"{name}: {reason}")
    script = tmp_path / "example.py"
    script.write_text(code, encoding="utf-8")
    env = {
        **os.environ,
        "MUJOCO_GL": "disable",
        "PRODVI_CACHE": str(tmp_path / "cache"),
        "PRODVI_PRIORS": str(tmp_path / "user_priors"),
        "PYTHONPATH": str(ROOT),
    }
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=550)
    assert result.returncode == 0, f"{name} failed:\n{code}\n--- stderr ---\n{result.stderr[-4000:]}"


def test_docs_build_without_warnings(tmp_path: Path):
    """``sphinx-build -W``: a docstring that is not valid reST, a broken reference or a missing page fails."""
    if importlib.util.find_spec("sphinx") is None:
        pytest.skip("sphinx is not installed (pip install -e '.[docs]')")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(tmp_path / "html")]
    result = subprocess.run(
        cmd, cwd=ROOT, env={**os.environ, "MUJOCO_GL": "disable"}, capture_output=True, text=True, timeout=580
    )
    assert result.returncode == 0, result.stderr[-6000:]
    assert "WARNING" not in result.stderr, result.stderr[-6000:]
    cli_page = (tmp_path / "html" / "cli.html").read_text(encoding="utf-8")
    assert "--shrink-alpha" in cli_page and "--restart-unextendable" in cli_page  # generated from the parsers


def _method_sections() -> set[str]:
    """The section titles of docs/method.rst (a line underlined by a line of ``=`` or ``-``)."""
    lines = (DOCS / "method.rst").read_text(encoding="utf-8").splitlines()
    return {
        lines[i]
        for i in range(len(lines) - 1)
        if lines[i].strip() and re.fullmatch(r"[=-]+", lines[i + 1]) and len(lines[i + 1]) >= len(lines[i])
    }


def test_package_cites_only_what_the_repository_holds():
    """No citation of a file outside the repository (the old ``SPEC``), and every
    ``docs/method.rst, 'Section'`` citation names a section of that page."""
    sections = _method_sections()
    cited, stray = [], []
    for path in sorted((ROOT / "sb3_prodvi").rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        stray += [f"{path.relative_to(ROOT)}: {m.group(0)}" for m in re.finditer(r"\bSPEC\b[^\n]{0,20}", text)]
        for m in re.finditer(r"docs/method\.rst,? ?\(?((?:'[^']+'(?:, )?)+)", text):
            cited += [(str(path.relative_to(ROOT)), title) for title in re.findall(r"'([^']+)'", m.group(1))]
    assert not stray, stray
    assert len(cited) >= 20, cited
    missing = [(path, title) for path, title in cited if title not in sections]
    assert not missing, f"cited sections not in docs/method.rst: {missing}"


def test_readme_commands_are_the_install_page_commands():
    """The README's two set-up commands, which CI runs, are the ones the install page shows."""
    readme = re.findall(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(encoding="utf-8"), re.DOTALL)
    install = (DOCS / "install.rst").read_text(encoding="utf-8")
    ci = [line for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines() if line.startswith("pip ")]
    assert ci == [readme[1]]  # CI runs the README's test command exactly
    assert readme[1].endswith("ruff check && ruff format --check && mypy sb3_prodvi && python -m pytest -q")
    for command in readme[:2]:
        assert f"\n   {command}\n" in install, command
