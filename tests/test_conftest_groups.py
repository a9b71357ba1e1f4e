"""tests/conftest.py's hooks for pytest-xdist, run in a pytest of their own (a copy of the conftest, no Ray):
the files that start Ray share one group and come first, every other file is a group of its own, and a test
outside those files during which a Ray session appears fails, naming its file."""

from __future__ import annotations

import re
from pathlib import Path

CONFTEST = Path(__file__).with_name("conftest.py").read_text()

# each test reports its group and fakes what a local Ray leaves behind: a session folder under $RAY_TMPDIR/ray
_BODY = """
import os, pathlib

def test_{name}(request):
    groups = [m.args[0] for m in request.node.iter_markers("xdist_group")]
    print("GROUP", request.node.path.name, groups)
    if {start}:
        pathlib.Path(os.environ["RAY_TMPDIR"], "ray", "session_{name}").mkdir(parents=True)
"""


def _project(pytester, start_in: set[str]) -> None:
    pytester.makeconftest(CONFTEST)
    for name in ("test_alpha", "test_sweep_ray", "test_omega"):
        pytester.makepyfile(**{name: _BODY.format(name=name.removeprefix("test_"), start=name in start_in)})


def test_ray_files_share_one_group_and_come_first_the_others_each_their_own(pytester):
    _project(pytester, start_in=set())
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-s", "-v")
    result.assert_outcomes(passed=3)
    groups = re.findall(r"GROUP (\S+) (\[[^]]*\])", result.stdout.str())  # -s: in the order the tests ran
    assert groups == [
        ("test_sweep_ray.py", "['ray']"),
        ("test_alpha.py", "['test_alpha.py']"),
        ("test_omega.py", "['test_omega.py']"),
    ]


def test_a_ray_session_outside_the_ray_files_fails_the_test_naming_its_file(pytester):
    _project(pytester, start_in={"test_sweep_ray", "test_omega"})
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    assert result.ret == 1  # test_sweep_ray may start Ray; test_omega may not: an error at its teardown
    result.assert_outcomes(passed=3, errors=1)
    result.stdout.fnmatch_lines(["*test_omega.py starts Ray: add it to RAY_FILES in tests/conftest.py*"])
    assert "test_alpha.py starts Ray" not in result.stdout.str()
