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

import subprocess
import sys
from pathlib import Path

import pytest

import sb3_prodvi
from tests._import_graph import (
    PACKAGE,
    STAGES,
    cycles,
    face_of,
    graph_of,
    package_edges,
    rule_violations,
    string_imports_between_parts,
)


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
    pkg = _write_package(
        tmp_path,
        {
            "__init__.py": '"""Face: names pkg.sandbox.pool in a docstring, which does not count."""\n'
            '_PUBLIC = {"Sandbox": "pkg.sandbox.pool"}\n',
            "prior/__init__.py": "",
            "prior/store.py": "from pkg.prior import repair\n",
            "prior/repair.py": (
                '"""Resolves pkg.sandbox at call time."""\nimport importlib\n\n\n'
                "def check():\n    return importlib.import_module('pkg.sandbox').check_prior\n"
            ),
            "prior/named.py": 'WHERE = "pkg.distill.pretrain"\n',
            "sandbox/__init__.py": "",
            "sandbox/pool.py": "def load():\n    from pkg.prior.store import load\n    return load\n",
            "distill/__init__.py": "",
            "distill/pretrain.py": "import torch\n",
            "common/__init__.py": "def make():\n    from pkg import envs\n    return envs\n",
            "envs.py": "import pkg.common\n",
            "registry.py": "import numpy\nfrom pkg import hyperparams\n",
            "hyperparams.py": "",
        },
    )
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
    pkg = _write_package(
        tmp_path,
        {
            "__init__.py": "",
            "prior/__init__.py": "",
            "prior/store.py": (
                "import importlib\n\n\ndef check():\n    return importlib.import_module('..sandbox', __package__).check\n"
            ),
            "prior/named.py": (
                "from importlib import import_module as load\n\n\ndef pool():\n"
                "    return load('..sandbox.pool', package='pkg.prior')\n"
            ),
            "prior/dunder.py": "def pool():\n    return __import__('sandbox.pool', globals(), None, ['x'], 2)\n",
            "prior/joined.py": (
                "import importlib\n\nWHERE = 'pkg' + '.distill' + '.pretrain'\n\n\ndef sandbox():\n"
                "    return importlib.import_module('pkg' + '.sandbox')\n"
            ),
            "prior/inside.py": (
                "import importlib\n\n\ndef describe():\n    return importlib.import_module('.describe', __package__)\n"
            ),
            "prior/describe.py": "",
            "sandbox/__init__.py": "",
            "sandbox/pool.py": "",
            "distill/__init__.py": "",
            "distill/pretrain.py": "",
        },
    )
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
    pkg = _write_package(
        tmp_path,
        {
            # like the real root: a lazy table whose algorithm names come from the registry
            "__init__.py": (
                "import importlib\nfrom pkg.registry import ALGORITHMS\n__version__ = '0'\n"
                "_PUBLIC = {**{name: f'pkg.{family}' for name, family in ALGORITHMS},\n"
                "           'pretrain_from_prior': 'pkg.distill', 'load_prior': 'pkg.prior.store'}\n\n\n"
                "def __getattr__(name):\n"
                "    return getattr(importlib.import_module(_PUBLIC[name]), name)\n"
            ),
            "registry.py": "ALGORITHMS = (('ProDVITD3', 'td3'),)\n",
            "td3/__init__.py": "from pkg.common import spaces\nProDVITD3 = object\n",
            "distill/__init__.py": "from pkg.prior import store\n\n\ndef pretrain_from_prior():\n    pass\n",
            "prior/__init__.py": "",
            "prior/store.py": (
                "def load_prior():\n    pass\n\n\ndef distil():\n    import pkg\n    return pkg.pretrain_from_prior\n"
            ),
            "prior/version.py": "import pkg\n\nVERSION = pkg.__version__\n",  # not a public name: no edge
            "prior/relative.py": "def distil():\n    from .. import pretrain_from_prior\n    return pretrain_from_prior\n",
            "common/__init__.py": "",
            "common/spaces.py": ("import pkg as root\n\n\ndef algorithm(name):\n    return getattr(root, name)\n"),
            "common/named.py": (
                "import importlib\n\n\ndef algo():\n    return getattr(importlib.import_module('pkg'), 'x')\n"
            ),
            "common/bound.py": (
                "import importlib\n\nROOT = importlib.import_module('pkg')\n\n\n"
                "def algo():\n    return getattr(ROOT, 'ProDVITD3')\n"
            ),
            "experiments/__init__.py": "",
            "experiments/run/train.py": (
                "from pkg import registry\n\n\ndef algorithm_class(i):\n    import pkg\n\n"
                "    return getattr(pkg, registry.ALGORITHMS[i][0])\n"
            ),
        },
    )
    assert face_of(pkg) == {"ProDVITD3": "pkg.td3", "pretrain_from_prior": "pkg.distill", "load_prior": "pkg.prior.store"}
    edges = package_edges(pkg)
    assert edges["pkg.prior.store"]["face"] == {"pkg.distill": "store.py:7, pkg.pretrain_from_prior"}
    assert edges["pkg.prior.relative"]["face"] == {"pkg.distill": "relative.py:2, from pkg import"}
    assert edges["pkg.prior.version"]["face"] == {}
    # a name that is not a constant may be any public name: every module of the face
    assert set(edges["pkg.common.spaces"]["face"]) == {"pkg.td3", "pkg.distill", "pkg.prior.store"}
    assert edges["pkg.common.bound"]["face"] == {"pkg.td3": "bound.py:7, getattr(ROOT, 'ProDVITD3')"}
    assert set(edges["pkg.experiments.run.train"]["face"]) == {"pkg.td3", "pkg.distill", "pkg.prior.store"}
    bad = rule_violations(edges)
    assert sorted(bad["stages"]) == [
        "pkg.prior.relative -> pkg.distill (relative.py:2, from pkg import)",
        "pkg.prior.store -> pkg.distill (store.py:7, pkg.pretrain_from_prior)",
    ]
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
    (pkg / "prior" / "store.py").write_text("def load_prior():\n    pass\n\n\ndef distil(pretrain):\n    return pretrain\n")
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
    for user in ("sb3_prodvi.experiments.run.config", "sb3_prodvi.zoo"):  # getattr(sb3_prodvi, spec.public_name)
        assert classes <= set(edges[user]["face"]), edges[user]["face"]
    users = ("experiments.run.config", "sb3_prodvi.zoo")
    assert not any(user in v for vs in rule_violations(edges).values() for v in vs for user in users)


def test_no_module_uses_a_bottom_of_file_reexport():
    offenders = [str(p) for p in PACKAGE.rglob("*.py") if "noqa: E402" in p.read_text(encoding="utf-8")]
    assert offenders == []


def _loaded_by(statement: str, prefixes: tuple[str, ...]) -> list[str]:
    code = f"import sys; {statement}; print(sorted(m for m in sys.modules if m.startswith({prefixes!r})))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return eval(out.stdout)  # a list literal printed by our own code


def test_prior_and_sandbox_import_without_torch():
    statement = (
        "import sb3_prodvi.prior, sb3_prodvi.sandbox, sb3_prodvi.prior.describe, sb3_prodvi.prior.generate, "
        "sb3_prodvi.prior.store, sb3_prodvi.prior.repair, sb3_prodvi.sandbox.check; "
        "from sb3_prodvi.prior import load_prior"
    )
    assert _loaded_by(statement, ("torch",)) == []


def test_importing_the_algorithm_loads_no_stage_module():
    stages = tuple(f"sb3_prodvi.{s}" for s in STAGES)
    assert _loaded_by("import sb3_prodvi.td3", stages) == []


def test_stage_one_does_not_answer_later_stages_names():
    import sb3_prodvi.prior as prior

    assert callable(prior.load_prior) and sb3_prodvi.load_prior is prior.load_prior
    with pytest.raises(AttributeError, match="no attribute 'PriorSandbox'"):
        prior.PriorSandbox  # noqa: B018 - the sandbox's names live in sb3_prodvi.sandbox only


# experiments/ in stages: one run <- a sweep; one run <- the report; one run <- the studies. The report reads what
# runs write (run.log's readers) and never imports the sweep; nothing below imports what stands above it.
EXPERIMENT_STAGES_MAY_IMPORT = {
    "run": {"run"},
    "sweep": {"run", "sweep"},
    "report": {"run", "report"},
    "studies": {"run", "studies"},
}


def test_experiments_stages_import_one_way(edges):
    prefix = "sb3_prodvi.experiments."
    stage_of = {m: m[len(prefix) :].split(".")[0] for m in edges if m.startswith(prefix)}
    assert set(stage_of.values()) == set(EXPERIMENT_STAGES_MAY_IMPORT) | {"__init__"} or set(stage_of.values()) == set(
        EXPERIMENT_STAGES_MAY_IMPORT
    )
    bad = [
        f"{m} -> {t} ({how})"
        for m, stage in stage_of.items()
        if stage in EXPERIMENT_STAGES_MAY_IMPORT
        for t, how in {**edges[m]["face"], **edges[m]["import"], **edges[m]["string"]}.items()
        if t in stage_of and stage_of[t] not in EXPERIMENT_STAGES_MAY_IMPORT[stage]
    ]
    assert bad == []
    flat = [p.name for p in (PACKAGE / "experiments").glob("*.py") if p.name != "__init__.py"]
    assert flat == []  # every module sits in the stage it belongs to
