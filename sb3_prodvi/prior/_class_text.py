"""The :class:`EnvDescription` and the Python class text it renders (shared by the Gym and DMC
describers, so that :mod:`describe` and :mod:`_dmc_describe` both import it and not each other).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field

from sb3_prodvi.prior import _mj_format as fmt

__all__ = ["EnvDescription", "compose_docstring", "finish_description", "render_class"]


@dataclass(frozen=True)
class EnvDescription:
    """The pieces of an environment description the prompt templates need.

    ``source`` is the full class text (docstring, ``__init__`` and an unimplemented
    ``do_simulation``); ``class_name``, ``docstring`` and ``init_body`` are its parts.
    """

    env_id: str
    domain: str  # folder name under priors/: the env id for Gym, the domain for DMC
    class_name: str
    docstring: str
    init_body: str
    obs_labels: tuple[str, ...]
    action_labels: tuple[str, ...]
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    source: str = field(default="")

    @property
    def obs_dim(self) -> int:
        return len(self.obs_labels)

    @property
    def act_dim(self) -> int:
        return len(self.action_labels)


_DO_SIMULATION_STUB = '''
    def do_simulation(self, observation: np.ndarray, action: np.ndarray) -> np.ndarray:
        """
        Apply the given action to the current observation and return the next observation.

        Parameters
        ----------
        observation : np.ndarray
            The current observation, shape (obs_dim,). See the class docstring for what
            each dimension means.
        action : np.ndarray
            The action applied during this step, shape (act_dim,). See the class docstring.

        Returns
        -------
        next_observation : np.ndarray
            The observation one environment step later, shape (obs_dim,).
        """
        # TODO: implement the simulation step here
        pass
'''


def render_class(class_name: str, docstring: str, init_body: str) -> str:
    """The full class text from its parts (also used for user-supplied pieces)."""
    doc = textwrap.indent(docstring.rstrip("\n"), " " * 4)
    body = textwrap.indent(init_body.rstrip("\n"), " " * 8)
    return (
        "import math\nimport numpy as np\n\n\n"
        f"class {class_name}:\n"
        f'    """\n{doc}\n    """\n\n'
        "    def __init__(self):\n"
        '        """\n        Initializes environmental configs and robotic states.\n        """\n'
        f"{body}\n"
        f"{_DO_SIMULATION_STUB}"
    )


def compose_docstring(description: str, action_space: str, action_labels, obs_space: str, obs_labels) -> str:
    """The class docstring: description, then both spaces listed dimension by dimension."""
    parts = ["Environment Description", "-" * 23, description.strip(), "", "Action Space", "-" * 12, action_space]
    parts += [f"action[{j}]: {label}" for j, label in enumerate(action_labels)]
    parts += ["", "Observation Space", "-" * 17, obs_space]
    parts += [f"observation[{i}]: {label}" for i, label in enumerate(obs_labels)]
    return "\n".join(parts) + "\n"


def finish_description(
    env_id, domain, class_name, description, obs_space, obs_labels, act_labels, low, high, init_lines
) -> EnvDescription:
    """An :class:`EnvDescription` from its labels, bounds and ``__init__`` lines (Gym and DMC)."""
    act_space = f"Box({fmt.num_list(low)}, {fmt.num_list(high)}, ({len(act_labels)},))"
    docstring = compose_docstring(description, act_space, act_labels, obs_space, obs_labels)
    init_body = "\n".join(init_lines)
    return EnvDescription(
        env_id=env_id,
        domain=domain,
        class_name=class_name,
        docstring=docstring,
        init_body=init_body,
        obs_labels=tuple(obs_labels),
        action_labels=tuple(act_labels),
        action_low=tuple(fmt.rounded(x) for x in low),
        action_high=tuple(fmt.rounded(x) for x in high),
        source=render_class(class_name, docstring, init_body),
    )
