"""The one table of tasks and the one table of algorithms; everything else reads them.

Tasks (:data:`TASKS`): the env id, its suite (``gym`` | ``dmc``), the paper's reference scores
(Gym only: DMControl is reported as raw return), which description builder of
:mod:`sb3_prodvi.prior.describe` writes its Python class (``gym_mujoco`` | ``dmc``, as data) and
its default budget (env steps of a paper run, :attr:`~sb3_prodvi.hyperparams.DomainSettings.default_budget`)
and whether the paper has its cells (``in_paper``: priors, results). Only ``in_paper`` rows enter the
``--tasks gym`` / ``dmc`` sets, the sweep presets and the report's Gym / DMC aggregates; any other row
is run by naming it (``--tasks Swimmer-v5``) and reported apart (suite ``other``).
``envs.PAPER_GYM_TASKS``, ``dmc.PAPER_DMC_TASKS``, ``prior.describe.GYM_MUJOCO_ENVS``,
``scores.REFERENCE_SCORES``, the sweep's task sets and budgets and the zoo read this table.

Algorithms (:data:`ALGORITHMS`): the ``--algo`` / rl-zoo3 name, its family (``td3`` | ``sac``) and
the public class name at the package root; the class itself is ``getattr(sb3_prodvi, spec.public_name)``.

To add a Gym task (say ``Swimmer-v5``): one :func:`gym_task` row below, its prior folder
``priors/Swimmer-v5/1/`` and its entry in each ``zoo_configs/*.yml``; ``in_paper=True`` once it has
the paper's cells (its priors and results), not before. A task or algorithm listed twice is refused
at import.

Imports only :mod:`sb3_prodvi.hyperparams` and the standard library, and names no module by
string: ``prior/`` reads it without torch, and no import circle can form through it.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import NamedTuple

from sb3_prodvi.hyperparams import DMC, GYM, domain_defaults

__all__ = [
    "ALGORITHMS",
    "DEFAULT_ALGORITHM",
    "FAMILIES",
    "SUITES",
    "TASKS",
    "AlgorithmSpec",
    "ReferenceScores",
    "TaskSpec",
    "algorithm",
    "algorithm_names",
    "default_budget",
    "dmc_task",
    "gym_task",
    "refuse_duplicates",
    "task",
    "task_ids",
]

SUITES = ("gym", "dmc")
FAMILIES = ("td3", "sac")


class ReferenceScores(NamedTuple):
    """Average returns of a uniform-random policy and of the deep reference agents (paper,
    Table "Reference scores"; Deep-TD3 / Deep-SAC measured at 1M environment steps)."""

    random: float
    deep_td3: float
    deep_sac: float


@dataclass(frozen=True)
class TaskSpec:
    """One task of the paper (or one a user adds)."""

    env_id: str
    suite: str  # gym | dmc
    scores: ReferenceScores | None  # None: reported as raw return (DMControl)
    describer: str  # the description builder of prior.describe: gym_mujoco | dmc
    default_budget: int  # env steps of a paper run
    in_paper: bool = False  # the paper has its cells: in the task sets, presets and aggregates

    def __post_init__(self) -> None:
        if self.suite not in SUITES:
            raise ValueError(f"task {self.env_id!r}: suite must be one of {', '.join(SUITES)}, got {self.suite!r}")
        if self.default_budget < 1:
            raise ValueError(f"task {self.env_id!r}: default_budget must be >= 1, got {self.default_budget}")


def gym_task(env_id: str, random: float, deep_td3: float, deep_sac: float, in_paper: bool = False) -> TaskSpec:
    """A Gymnasium MuJoCo task row: Deep-TD3/SAC-normalised scores, the Gym budget."""
    return TaskSpec(env_id, "gym", ReferenceScores(random, deep_td3, deep_sac), "gym_mujoco", GYM.default_budget, in_paper)


def dmc_task(env_id: str, in_paper: bool = False) -> TaskSpec:
    """A DeepMind Control task row (``dm_control/<domain>-<task>-v0``): raw returns, the DMC budget."""
    return TaskSpec(env_id, "dmc", None, "dmc", DMC.default_budget, in_paper)


def refuse_duplicates(kind: str, names: list[str]) -> None:
    """Raise a one-line ValueError naming every name listed more than once in a table."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"registry: {kind} listed more than once: {', '.join(twice)} (one row each)")


#: The paper's tasks, one row each (a task of one's own: a row without ``in_paper``).
TASKS: tuple[TaskSpec, ...] = (
    gym_task("Ant-v5", random=-0.6, deep_td3=3908.0, deep_sac=5979.0, in_paper=True),
    gym_task("HalfCheetah-v5", random=-265.0, deep_td3=13528.0, deep_sac=14824.0, in_paper=True),
    gym_task("Hopper-v5", random=25.1, deep_td3=3009.0, deep_sac=2926.0, in_paper=True),
    gym_task("Humanoid-v5", random=92.2, deep_td3=2897.0, deep_sac=4958.0, in_paper=True),
    gym_task("Walker2d-v5", random=5.1, deep_td3=4831.0, deep_sac=3640.0, in_paper=True),
    dmc_task("dm_control/dog-stand-v0", in_paper=True),
    dmc_task("dm_control/dog-walk-v0", in_paper=True),
    dmc_task("dm_control/dog-trot-v0", in_paper=True),
    dmc_task("dm_control/dog-run-v0", in_paper=True),
    dmc_task("dm_control/humanoid-stand-v0", in_paper=True),
    dmc_task("dm_control/humanoid-walk-v0", in_paper=True),
    dmc_task("dm_control/humanoid-run-v0", in_paper=True),
)
refuse_duplicates("tasks", [t.env_id for t in TASKS])


@dataclass(frozen=True)
class AlgorithmSpec:
    """One algorithm: its ``--algo`` / rl-zoo3 name, family and public class name."""

    name: str
    family: str  # td3 | sac
    public_name: str  # the class at the package root: getattr(sb3_prodvi, public_name)

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"algorithm {self.name!r}: family must be one of {', '.join(FAMILIES)}, got {self.family!r}")

    @property
    def is_prodvi(self) -> bool:
        """The paper's backbone (NormMethod, aux loss, takes a prior), not a Deep reference agent."""
        return self.name.startswith("prodvi_")


#: The four algorithms, one row each.
ALGORITHMS: tuple[AlgorithmSpec, ...] = (
    AlgorithmSpec("prodvi_td3", "td3", "ProDVITD3"),
    AlgorithmSpec("prodvi_sac", "sac", "ProDVISAC"),
    AlgorithmSpec("deep_td3", "td3", "DeepTD3"),
    AlgorithmSpec("deep_sac", "sac", "DeepSAC"),
)
refuse_duplicates("algorithms", [a.name for a in ALGORITHMS])
refuse_duplicates("algorithm classes", [a.public_name for a in ALGORITHMS])

#: The algorithm a command runs when none is named (``prodvi train``, ``TrainConfig``, ``prodvi zoo``).
DEFAULT_ALGORITHM = ALGORITHMS[0].name


def task_ids(suite: str | None = None, describer: str | None = None, in_paper: bool | None = None) -> tuple[str, ...]:
    """The ids of :data:`TASKS`, in table order; only those of ``suite`` / ``describer`` / ``in_paper`` when given."""
    if suite is not None and suite not in SUITES:
        raise ValueError(f"suite must be one of {', '.join(SUITES)}, got {suite!r}")
    return tuple(
        t.env_id
        for t in TASKS
        if suite in (None, t.suite) and describer in (None, t.describer) and in_paper in (None, t.in_paper)
    )


def task(env_id: str) -> TaskSpec | None:
    """The row of ``env_id``, or None for a task outside the table (a user's own env)."""
    return next((t for t in TASKS if t.env_id == env_id), None)


def default_budget(env_id: str) -> int:
    """Env steps of a paper run on ``env_id``: its row's, else its domain's (Gym or DMC settings)."""
    spec = task(env_id)
    return spec.default_budget if spec is not None else domain_defaults(env_id).default_budget


def algorithm_names() -> tuple[str, ...]:
    """The ``--algo`` names, in table order."""
    return tuple(a.name for a in ALGORITHMS)


def algorithm(name: str) -> AlgorithmSpec:
    """The row of an ``--algo`` name.

    :raises ValueError: an unknown name, naming the known ones (and the closest).
    """
    for spec in ALGORITHMS:
        if spec.name == name:
            return spec
    close = difflib.get_close_matches(str(name), algorithm_names(), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise ValueError(f"unknown algorithm {name!r}{hint}; choose one of {', '.join(algorithm_names())}")
