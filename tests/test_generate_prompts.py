"""The prior-generation prompts: the analysis fenced safely in the code prompt, and the observation
clip and failure limit stated from the settings (no template writes a number)."""

from __future__ import annotations

import dataclasses
import re


def test_code_prompt_fences_the_analysis_safely():
    from sb3_prodvi.prior import prompts
    from sb3_prodvi.prior.describe import describe

    desc = describe("Pendulum-v1")
    analysis = "Step 1: uses ```python\nx = {1: 2}\n``` inside $dollar"
    text = prompts.code_prompt(desc, analysis)
    assert "\n````\n" + analysis + "\n````\n" in text  # a fence longer than the analysis' own
    assert text.startswith(prompts.analysis_prompt(desc)) and "observation[..., 0]" in text


def test_the_prompts_state_the_clip_and_failure_limit_of_the_settings(monkeypatch):
    """The LLM is told the observation range the check and the distillation use (``NORM.clip_obs``)
    and the failure limit of the check (``SANDBOX.max_failure_rate``): after a change of either the
    prompts say the new number; no template writes one."""
    from sb3_prodvi import hyperparams
    from sb3_prodvi.prior import prompts
    from sb3_prodvi.prior.describe import describe

    desc = describe("Pendulum-v1")
    default = prompts.code_prompt(desc, "Step 1.")
    assert "entries in [-10, 10] and any action" in default
    assert "clipped to [-10, 10]" in prompts.repair_prompt("report", "x = 1", 1, 2)
    monkeypatch.setattr(hyperparams, "NORM", dataclasses.replace(hyperparams.NORM, clip_obs=5.0))
    monkeypatch.setattr(hyperparams, "SANDBOX", dataclasses.replace(hyperparams.SANDBOX, max_failure_rate=0.005))
    code, repair = prompts.code_prompt(desc, "Step 1."), prompts.repair_prompt("report", "x = 1", 1, 2)
    assert "entries in [-5, 5] and any action" in code and "[-10, 10]" not in code
    assert "clipped to [-5, 5]" in repair and "at most 0.5% of the inputs" in repair and "[-10, 10]" not in repair
    assert "[-2.5, 2.5]" in prompts.code_prompt(desc, "Step 1.", obs_clip=2.5)
    for name in prompts.TEMPLATE_NAMES:
        text = (prompts.prompts_dir() / f"{name}.txt").read_text()
        # no range, clip or rate stated as a number: they come from the settings
        stated = re.findall(r"±\s*\d|\d\s*%|\[-?\d+(?:\.\d+)?,\s*-?\d+(?:\.\d+)?\]", text)
        assert stated == [], (name, stated)
