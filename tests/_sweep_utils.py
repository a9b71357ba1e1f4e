"""Settings shared by the ``prodvi sweep`` tests (tests/test_sweep*.py)."""

from __future__ import annotations

# tiny runs: a few hundred steps, small networks, one evaluation episode, a small synthetic set
TINY = dict(learning_starts=100, hidden_dim=16, eval_freq=150, eval_episodes=1, n_synthetic=2000)
