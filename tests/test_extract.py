"""Pulling the prior program out of an LLM reply (``sb3_prodvi.prior.extract``): no server needed."""

from __future__ import annotations

import pytest

from sb3_prodvi.prior.extract import ExtractionError, extract_program, fenced_blocks, strip_think

PROGRAM = """import numpy as np

def do_simulation(observation, action):
    return np.asarray(observation) + 0.01 * np.asarray(action)
"""

HELPER = "def torque(a):\n    return 200.0 * a\n"
COMBINED = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n    return observation + 0.0 * np.sum(torque(action))\n"
)


def test_extract_unfenced_response():
    assert extract_program(PROGRAM) == PROGRAM


def test_extract_picks_last_valid_of_several_blocks():
    text = f"```python\n{PROGRAM}```\nbetter:\n```py\n{PROGRAM.replace('0.01', '0.02')}```\n```\nnot code\n```"
    assert "0.02" in extract_program(text) and "0.01" not in extract_program(text)


def test_extract_unterminated_last_block_and_think():
    text = f"<think>```python\ndef do_simulation(o, a):\n    return o\n```</think>Final:\n```python\n{PROGRAM}"
    assert strip_think(text).startswith("Final:")
    assert extract_program(text).strip() == PROGRAM.strip()
    assert len(fenced_blocks("```\na\n```\n```python\nb")) == 2


def test_extract_brings_helpers_from_earlier_blocks():
    text = f"Step 1:\n```python\n{HELPER}```\nCombined:\n```python\n{COMBINED}```"
    program = extract_program(text)
    namespace: dict = {}
    exec(compile(program, "<prior>", "exec"), namespace)  # our own test program
    assert "def torque" in program and namespace["do_simulation"](1.0, 1.0) == 1.0


def test_extract_wraps_a_method_and_adds_numpy_import():
    text = (
        "```python\nclass Hopper:\n    def __init__(self):\n        self.k = 2.0\n\n"
        "    def do_simulation(self, observation, action):\n        return np.asarray(observation) * self.k\n```"
    )
    program = extract_program(text)
    assert program.startswith("import numpy as np")
    namespace: dict = {}
    exec(compile(program, "<prior>", "exec"), namespace)
    assert namespace["do_simulation"](3.0, None) == 6.0


def test_extract_rejects_bad_blocks_with_reasons():
    with pytest.raises(ExtractionError, match=r"does not parse.*imports os"):
        extract_program(
            "```python\ndef do_simulation(:\n```\n```python\nimport os\ndef do_simulation(o, a):\n    return o\n```"
        )
    with pytest.raises(ExtractionError, match="does not define do_simulation"):
        extract_program("```python\nx = 1\n```")


def test_extract_handles_a_stray_self_argument():
    program = extract_program("def do_simulation(self, observation, action):\n    return observation\n")
    namespace: dict = {}
    exec(compile(program, "<prior>", "exec"), namespace)
    assert namespace["do_simulation"](5.0, 0.0) == 5.0
