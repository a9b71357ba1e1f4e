"""Load and fill the ProDVI prompt templates (docs/method.rst, 'Prior generation', item 2).

The templates are plain text files in the repository's top-level ``prompts/`` folder:

* ``analysis_a.txt`` — Part A: the environment class with an unimplemented ``do_simulation``;
* ``analysis_b.txt`` — Part B: the step format of the dynamics analysis;
* ``code_generation.txt`` — Part A + B, the analysis in a fenced block, then the request for
  one complete ``do_simulation``;
* ``repair.txt`` — sent in the same conversation when a program is rejected: the check report
  and the program, asking for a corrected one (``prodvi generate --repair N``);
* ``xml_config.txt``, ``dmc_parser.txt`` — the paper's optional description helpers, shipped as
  its text; the pipeline does not send them (``fill("xml_config", ...)`` fills one by hand).

Numbers the prompts state are rendered from the settings, never written in a template:
``$obs_clip`` (the range of the check's and the distillation's observations, ``NORM.clip_obs``)
and ``$max_failure_percent`` (``SANDBOX.max_failure_rate``), read when the prompt is built.

Placeholders are ``string.Template`` names (``$class_source``), so the braces of Python code
in the templates or in the substituted text need no escaping; substitution is strict (a
missing value is an error, substituted text is never re-scanned). The folder is
``$PRODVI_PROMPTS`` if set, else the templates shipped inside the package (packaged as
``sb3_prodvi._data.prompts``; the top-level ``prompts/`` of an editable install or checkout).
"""

from __future__ import annotations

import os
import re
import string
from pathlib import Path

from sb3_prodvi import hyperparams
from sb3_prodvi.prior.describe import EnvDescription

TEMPLATE_NAMES = ("analysis_a", "analysis_b", "code_generation", "repair", "xml_config", "dmc_parser")


def prompts_dir() -> Path:
    """The folder holding the ``*.txt`` templates (raises ``FileNotFoundError`` if none is found)."""
    from sb3_prodvi._data import data_dir

    if os.environ.get("PRODVI_PROMPTS"):
        folder = Path(os.environ["PRODVI_PROMPTS"]).expanduser()
        source = "$PRODVI_PROMPTS"
    else:
        folder, source = data_dir("prompts"), "the installed package"
    if not (folder / "analysis_a.txt").is_file():
        raise FileNotFoundError(f"prompt templates not found: {folder} (from {source}) holds no analysis_a.txt")
    return folder


def load_template(name: str) -> string.Template:
    """The template ``prompts/<name>.txt``."""
    if name not in TEMPLATE_NAMES:
        raise ValueError(f"unknown prompt template {name!r}; known: {', '.join(TEMPLATE_NAMES)}")
    return string.Template((prompts_dir() / f"{name}.txt").read_text(encoding="utf-8"))


def fill(name: str, **values: str) -> str:
    """Fill template ``name``; every placeholder must be given (``ValueError`` otherwise)."""
    template = load_template(name)
    try:
        return template.substitute(**values).rstrip("\n")
    except KeyError as exc:
        raise ValueError(f"prompt template {name!r} needs a value for {exc.args[0]!r}") from exc


def fence_for(text: str) -> str:
    """A code fence longer than any backtick run inside ``text`` (so ``text`` cannot close it)."""
    longest = max((len(run) for run in re.findall(r"`+", text)), default=0)
    return "`" * max(3, longest + 1)


def analysis_prompt(desc: EnvDescription, class_source: str | None = None) -> str:
    """The dynamics-analysis prompt: Part A (the class) followed by Part B (the step format)."""
    part_a = fill(
        "analysis_a", env_id=desc.env_id, class_name=desc.class_name, class_source=(class_source or desc.source).rstrip("\n")
    )
    part_b = fill("analysis_b", class_name=desc.class_name)
    return f"{part_a}\n\n{part_b}"


def _number(value: float) -> str:
    return f"{float(value):g}"


def code_prompt(desc: EnvDescription, analysis: str, class_source: str | None = None, obs_clip: float | None = None) -> str:
    """The code-generation prompt: the analysis prompt, the analysis, then the code request.

    :param obs_clip: the observation range the program must handle (default ``NORM.clip_obs``).
    """
    analysis = analysis.strip("\n")
    clip = hyperparams.NORM.clip_obs if obs_clip is None else obs_clip
    return fill(
        "code_generation",
        analysis_prompt=analysis_prompt(desc, class_source),
        analysis=analysis,
        fence=fence_for(analysis),
        obs_clip=_number(clip),
    )


def repair_prompt(
    report: str,
    program: str | None,
    round_: int,
    rounds: int,
    obs_clip: float | None = None,
    max_failure_rate: float | None = None,
) -> str:
    """The repair request for round ``round_`` of ``rounds``: the check ``report`` and the rejected
    ``program`` (``None`` when no program could be extracted from the reply). The check it
    describes clips observations to ``obs_clip`` (default ``NORM.clip_obs``) and lets at most
    ``max_failure_rate`` of the inputs fail (default ``SANDBOX.max_failure_rate``)."""
    clip = hyperparams.NORM.clip_obs if obs_clip is None else obs_clip
    rate = hyperparams.SANDBOX.max_failure_rate if max_failure_rate is None else max_failure_rate
    report = report.strip("\n")
    program = (
        program if program is not None else "# (no program could be extracted from your reply: see the report above)"
    ).strip("\n")
    return fill(
        "repair",
        report=report,
        program=program,
        round=str(round_),
        rounds=str(rounds),
        fence=fence_for(report),
        program_fence=fence_for(program),
        obs_clip=_number(clip),
        max_failure_percent=_number(100 * rate),
    )
