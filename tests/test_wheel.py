"""The built wheel ships the priors and prompt templates (issue 7, item 2).

Builds a wheel from a copy of the checkout, installs it (``--no-deps``) into a fresh venv that
borrows torch & co. from the environment running the tests, and runs the package from a temporary
cwd, so the checkout (and the running environment's editable install) cannot be what answers:
every test asserts the imported files are the venv's.

The venv borrows through a ``.pth`` file listing the running interpreter's site-packages folders
(whatever it is: a venv, conda, the system), not ``--system-site-packages``: from inside a venv
that flag borrows the *base* interpreter's packages, where torch may well be missing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "sb3_prodvi")


def _package_data_dirs() -> list[str]:
    """The top-level folders pyproject.toml maps into the package (priors/, prompts/, ...)."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        return ["priors", "prompts"]
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    return sorted(config["tool"]["setuptools"]["package-dir"].values())


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 300) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _running_site_packages() -> list[str]:
    """The site-packages folders on this interpreter's ``sys.path`` (venv, conda or system)."""
    return [p for p in sys.path if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()]


def _borrowing_venv(venv_dir: Path, env: dict[str, str]) -> Path:
    """A new venv (no pip of its own) that sees this environment's packages after its own; its python.

    The ``.pth`` holds plain folders: their own ``.pth`` files (an editable install of sb3-prodvi
    among them) are not run, so only a package installed into the venv can answer as sb3_prodvi.
    """
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv_dir)], cwd=venv_dir.parent, env=env)
    python = venv_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    purelib = Path(
        _run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=venv_dir.parent, env=env
        ).strip()
    )
    (purelib / "_borrowed_site_packages.pth").write_text("\n".join(_running_site_packages()) + "\n", encoding="utf-8")
    return python


def _no_build_isolation() -> list[str]:
    """Build with this environment's setuptools when it has one (no index needed), else let pip fetch it."""
    import importlib.util

    return ["--no-build-isolation"] if importlib.util.find_spec("setuptools") is not None else []


def _copy_sources(src: Path) -> None:
    """Copy what the build needs from the checkout to ``src`` (not its caches or egg-info)."""
    src.mkdir()
    for name in (*SOURCES, *_package_data_dirs()):
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(REPO / name, src / name)


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """(python, prodvi, cwd, env) of a venv with only the built wheel of sb3-prodvi."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    _copy_sources(src)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env.update(
        MUJOCO_GL="disable",
        PIP_DISABLE_PIP_VERSION_CHECK="1",
        PYTHONNOUSERSITE="1",
        PRODVI_PRIORS=str(base / "user_priors"),
        PRODVI_CACHE=str(base / "cache"),
    )
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", *_no_build_isolation(), "-w", str(base / "dist"), str(src)],
        cwd=base,
        env=env,
    )
    wheels = list((base / "dist").glob("sb3_prodvi-*.whl"))
    assert len(wheels) == 1, wheels
    venv_dir = base / "venv"
    python = _borrowing_venv(venv_dir, env)
    bindir = python.parent
    _run(
        [str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--force-reinstall", str(wheels[0])],
        cwd=base,
        env=env,
    )
    cwd = base / "cwd"  # neither the checkout nor the source copy
    cwd.mkdir()
    return python, bindir / "prodvi", cwd, env, venv_dir


def test_wheel_holds_the_package_data(venv):
    python, _, cwd, env, venv_dir = venv
    out = _run(
        [
            str(python),
            "-c",
            "import sb3_prodvi, sb3_prodvi._data as d; print(sb3_prodvi.__file__); "
            "print(d.data_dir('priors')); print(d.data_dir('prompts'))",
        ],
        cwd=cwd,
        env=env,
    )
    package, priors, prompts = (Path(line) for line in out.splitlines())
    for path in (package, priors, prompts):
        assert venv_dir in path.parents, f"{path} is not the venv's: the checkout or the editable install answered"
    assert priors == package.parent / "_data" / "priors" and (priors / "Hopper-v5" / "1" / "prior.py").is_file()
    assert (package.parent / "py.typed").is_file()  # PEP 561: type checkers read the installed package's hints
    assert sorted(p.name for p in prompts.glob("*.txt")) == sorted(p.name for p in (REPO / "prompts").glob("*.txt"))
    shipped = sorted(
        str(p.relative_to(REPO / "priors"))
        for p in (REPO / "priors").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    )
    installed = [p for p in priors.rglob("*") if p.is_file() and "__pycache__" not in p.parts]  # pip compiles *.py
    assert sorted(str(p.relative_to(priors)) for p in installed) == shipped


def test_the_venv_borrows_the_running_environments_packages(venv):
    """torch and numpy come from the environment running the tests, wherever that is."""
    python, _, cwd, env, _ = venv
    out = _run([str(python), "-c", "import numpy, torch; print(torch.__file__); print(numpy.__file__)"], cwd=cwd, env=env)
    borrowed = [Path(p) for p in _running_site_packages()]
    for module_file in (Path(line) for line in out.splitlines()):
        assert any(site in module_file.parents for site in borrowed), (module_file, borrowed)


def test_load_prior_and_prompts_from_the_wheel(venv):
    python, _, cwd, env, venv_dir = venv
    code = (
        "from sb3_prodvi import load_prior\n"
        "from sb3_prodvi.prior.describe import describe\n"
        "from sb3_prodvi.prior.prompts import analysis_prompt, code_prompt\n"
        "p = load_prior('Hopper-v5')\n"
        "print(p.path)\n"
        "text = code_prompt(describe('Hopper-v5'), p.analysis)\n"
        "assert 'def do_simulation' in text and '$class_source' not in text, text[:300]\n"
        "print(len(analysis_prompt(describe('Hopper-v5'))))\n"
    )
    path, n_chars = _run([str(python), "-c", code], cwd=cwd, env=env).splitlines()
    assert venv_dir in Path(path).parents and Path(path).name == "1"
    assert int(n_chars) > 1000


def test_prodvi_check_from_the_wheel(venv):
    _, prodvi, cwd, env, venv_dir = venv
    out = _run([str(prodvi), "check", "Hopper-v5", "--n", "300"], cwd=cwd, env=env)
    first = out.splitlines()[0]
    assert first.startswith("prior: ") and str(venv_dir) in first, first
    assert "verdict: OK" in out


def test_editable_install_reads_the_top_level_folders(tmp_path):
    """``pip install -e`` (what CI uses) finds the same data in the checkout's priors/ and prompts/."""
    src = tmp_path / "src"
    _copy_sources(src)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PYTHONNOUSERSITE="1", PRODVI_PRIORS=str(tmp_path / "user"))
    python = _borrowing_venv(tmp_path / "venv", env)
    _run(
        [str(python), "-m", "pip", "install", "--no-deps", "--no-index", *_no_build_isolation(), "-e", str(src)],
        cwd=tmp_path,
        env=env,
    )
    out = _run(
        [
            str(python),
            "-c",
            "import sb3_prodvi; from sb3_prodvi import load_prior; "
            "from sb3_prodvi.prior.prompts import prompts_dir; "
            "print(sb3_prodvi.__file__); print(load_prior('Hopper-v5').path); print(prompts_dir())",
        ],
        cwd=tmp_path,
        env=env,
    )
    package, prior, prompts = (Path(line) for line in out.splitlines())
    assert package == src / "sb3_prodvi" / "__init__.py"
    assert prior == src / "priors" / "Hopper-v5" / "1" and prompts == src / "prompts"


def test_prodvi_train_with_the_shipped_prior_from_the_wheel(venv):
    _, prodvi, cwd, env, _venv_dir = venv
    out = _run(
        [
            str(prodvi),
            "train",
            "Hopper-v5",
            "--prior",
            "1",
            "--synthetic",
            "2000",
            "--steps",
            "60",
            "--learning-starts",
            "30",
            "--hidden-dim",
            "32",
            "--eval-episodes",
            "1",
            "--eval-freq",
            "60",
        ],
        cwd=cwd,
        env={**env, "OMP_NUM_THREADS": "1"},
        timeout=600,
    )
    assert "prior #1: 2000 synthetic transitions" in out and "final evaluation return" in out
