"""LAP prioritised replay: priority formula, max-priority for new data, proportional sampling."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_prodvi.common.buffers import LAPReplayBuffer, SumTree, lap_priority
from sb3_prodvi.hyperparams import LAP

OBS, ACT = spaces.Box(-np.inf, np.inf, (3,), np.float32), spaces.Box(-1, 1, (2,), np.float32)


def fill(buf: LAPReplayBuffer, n: int) -> None:
    """Transition t has obs[0] == t (and env index in obs[1]) so a sample tells where it came from."""
    for t in range(n):
        obs = np.stack([[t, e, 0.0] for e in range(buf.n_envs)]).astype(np.float32)
        buf.add(obs, obs, np.zeros((buf.n_envs, 2)), np.zeros(buf.n_envs), np.zeros(buf.n_envs), [{}] * buf.n_envs)


def test_lap_priority_formula():
    td = th.tensor([0.0, 0.5, 1.0, 2.0, 10.0])
    expected = np.maximum(td.numpy(), 1.0) ** 0.4
    np.testing.assert_allclose(lap_priority(td, 0.4, 1.0).numpy(), expected, rtol=1e-6)
    np.testing.assert_allclose(lap_priority(td, priority_exponent=1.0, min_priority=0.0).numpy(), td.numpy())


def test_the_buffer_takes_the_priority_exponent_of_the_lap_settings():
    """Newcomer item (a): ``LAP.priority_exponent`` (hyperparams.py) is the buffer's default, and the
    buffer's priorities follow its own exponent."""
    assert (LAP.priority_exponent, LAP.min_priority) == (0.4, 1.0)  # the paper's
    assert LAPReplayBuffer(10, OBS, ACT, device="cpu").priority_exponent == LAP.priority_exponent
    for exponent in (0.4, 0.6, 1.0):
        buf = LAPReplayBuffer(10, OBS, ACT, device="cpu", priority_exponent=exponent)
        fill(buf, 4)
        buf.sample(4)
        buf.update_priorities_from_td(th.full((4,), 9.0))  # every sampled slot: 9 ** exponent
        assert buf.max_priority == pytest.approx(9.0**exponent)
        filled = buf.priorities()[:4, 0]
        assert np.isclose(filled, 9.0**exponent).any() and np.all(np.isin(filled.round(6), [1.0, round(9.0**exponent, 6)]))


def test_a_buffer_pickled_with_alpha_loads_with_it_as_its_exponent(tmp_path):
    """A buffer saved before issue 16 carries ``alpha``: it loads, and its exponent is that value."""
    import pickle

    buf = LAPReplayBuffer(10, OBS, ACT, device="cpu", priority_exponent=0.7)
    state = buf.__dict__.copy()
    state["alpha"] = state.pop("priority_exponent")
    old = LAPReplayBuffer.__new__(LAPReplayBuffer)
    old.__dict__.update(state)  # the object as the old class pickled it
    data = pickle.dumps(old)
    loaded = pickle.loads(data)
    assert loaded.priority_exponent == 0.7 and not hasattr(loaded, "alpha")
    fill(loaded, 2)
    loaded.sample(2)
    loaded.update_priorities_from_td(th.tensor([4.0, 4.0]))
    assert loaded.max_priority == pytest.approx(4.0**0.7)


def test_sum_tree_find_and_total():
    tree = SumTree(5)
    tree.set(np.arange(5), np.array([1.0, 2.0, 3.0, 4.0, 0.0]))
    assert tree.total == pytest.approx(10.0)
    # intervals: [0,1) -> 0, [1,3) -> 1, [3,6) -> 2, [6,10) -> 3; leaf 4 has zero mass
    np.testing.assert_array_equal(tree.find(np.array([0.0, 0.99, 1.0, 2.99, 3.0, 6.0, 9.999])), [0, 0, 1, 1, 2, 3, 3])
    tree.set(np.array([1, 1]), np.array([5.0, 0.5]))  # duplicate index: last value wins
    assert tree.total == pytest.approx(8.5)


def test_new_transitions_get_running_max_priority():
    buf = LAPReplayBuffer(100, OBS, ACT, device="cpu")
    fill(buf, 10)
    np.testing.assert_allclose(buf.priorities()[:10, 0], 1.0)
    buf.sample(8)
    buf.update_priorities(np.full(8, 3.0))
    assert buf.max_priority == pytest.approx(3.0)
    fill(buf, 1)
    assert buf.priorities()[10, 0] == pytest.approx(3.0)
    buf.sample(8)
    buf.update_priorities(np.full(8, 0.1))  # lower priorities never lower the running max
    assert buf.max_priority == pytest.approx(3.0)


def test_sampling_frequency_is_proportional_to_priority():
    np.random.seed(0)
    buf = LAPReplayBuffer(16, OBS, ACT, device="cpu")
    fill(buf, 4)
    buf.tree.set(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    counts = np.zeros(4)
    for _ in range(200):
        data = buf.sample(512)
        counts += np.bincount(data.observations[:, 0].long().numpy(), minlength=4)
    freq = counts / counts.sum()
    np.testing.assert_allclose(freq, [0.1, 0.2, 0.3, 0.4], atol=0.01)
    # samples are the transitions at the sampled leaves
    np.testing.assert_array_equal(data.observations[:, 0].long().numpy(), buf.last_sampled_leaves)


def test_update_priorities_targets_the_sampled_leaves():
    np.random.seed(1)
    buf = LAPReplayBuffer(64, OBS, ACT, device="cpu")
    fill(buf, 32)
    data = buf.sample(16)
    new = np.linspace(1.0, 4.0, 16)
    buf.update_priorities(th.tensor(new))
    rows = data.observations[:, 0].long().numpy()
    last = {r: p for r, p in zip(rows, new, strict=True)}  # duplicates: the last write wins
    for r, p in last.items():
        assert buf.priorities()[r, 0] == pytest.approx(p)
    untouched = np.setdiff1d(np.arange(32), rows)
    np.testing.assert_allclose(buf.priorities()[untouched, 0], 1.0)
    with pytest.raises(ValueError):
        buf.update_priorities(np.ones(3))


def test_multiple_envs_have_their_own_leaves():
    np.random.seed(2)
    buf = LAPReplayBuffer(150, OBS, ACT, device="cpu", n_envs=3)  # SB3: 150 // 3 positions
    fill(buf, 20)
    assert buf.priorities().shape == (50, 3)
    buf.tree.set(np.arange(150), np.zeros(150))
    buf.tree.set(np.array([5 * 3 + 2]), np.array([1.0]))  # only (pos 5, env 2) can be drawn
    data = buf.sample(32)
    np.testing.assert_array_equal(data.observations[:, 0].numpy(), 5)
    np.testing.assert_array_equal(data.observations[:, 1].numpy(), 2)


def test_wrap_around_overwrites_priority_with_max():
    buf = LAPReplayBuffer(8, OBS, ACT, device="cpu")
    fill(buf, 8)
    buf.tree.set(np.arange(8), np.full(8, 0.5))
    buf.max_priority = 7.0
    fill(buf, 2)  # overwrites slots 0 and 1
    np.testing.assert_allclose(buf.priorities()[:, 0], [7.0, 7.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])


def test_empty_and_unsupported():
    buf = LAPReplayBuffer(8, OBS, ACT, device="cpu")
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4)
    with pytest.raises(RuntimeError):
        buf.update_priorities(np.ones(4))
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        LAPReplayBuffer(8, OBS, ACT, optimize_memory_usage=True)


def _arrays(buf) -> dict[str, np.ndarray]:
    """Every array the buffer holds (any new one too), and the sum tree's nodes."""
    return {k: v for k, v in vars(buf).items() if isinstance(v, np.ndarray)} | {"tree": buf.tree.nodes}


@pytest.mark.parametrize("filled", [0, 1, 600, 1000, 1700])
def test_a_pickled_buffer_holds_its_filled_rows_only_and_loads_as_it_was(filled):
    """Not yet full: only the rows up to ``pos`` and the priority leaves in use are pickled (a checkpoint of
    a 1M buffer at 190k steps is a sixth of its whole size), and the loaded buffer equals the original array
    by array, the sum tree's rebuilt inner nodes bit for bit, and draws the same batches. Full (1000, and
    1700 after wrapping): all of it."""
    import pickle

    buf = LAPReplayBuffer(2000, OBS, ACT, device="cpu", n_envs=2)  # 1000 rows of 2 envs
    assert buf.buffer_size == 1000
    fill(buf, filled)
    buf.rng = np.random.default_rng(3)
    for _ in range(5 if filled else 0):  # priorities of many magnitudes: the tree's inner sums are not round
        buf.sample(256)
        buf.update_priorities(buf.rng.lognormal(0.0, 2.0, 256))
    data = pickle.dumps(buf)
    loaded = pickle.loads(data)
    assert "_pickled_rows" not in loaded.__dict__ and (loaded.pos, loaded.full) == (buf.pos, buf.full)
    got, want = _arrays(loaded), _arrays(buf)
    assert got.keys() == want.keys()
    for name in want:
        assert got[name].dtype == want[name].dtype and np.array_equal(got[name], want[name]), name
    row_bytes = sum(a[0].nbytes for k, a in want.items() if k != "tree")
    used = min(filled, 1000) * 2  # leaves: one a slot
    assert len(data) < used * 8 + row_bytes * min(filled, 1000) + 4096
    if filled:
        a, b = buf.sample(64), loaded.sample(64)
        assert np.array_equal(a.observations.numpy(), b.observations.numpy())


def test_a_memory_optimised_uniform_buffer_keeps_the_row_that_holds_its_last_next_observation():
    import pickle

    from sb3_prodvi.common.buffers import UniformReplayBuffer

    buf = UniformReplayBuffer(50, OBS, ACT, device="cpu", optimize_memory_usage=True, handle_timeout_termination=False)
    for t in range(7):
        obs = np.full((1, 3), t, np.float32)
        buf.add(obs, obs + 100, np.zeros((1, 2)), np.zeros(1), np.zeros(1), [{}])
    loaded = pickle.loads(pickle.dumps(buf))
    assert loaded.observations[7, 0, 0] == 106  # the next observation of the last transition
    assert np.array_equal(loaded.observations, buf.observations)


def test_a_buffer_pickled_whole_by_an_older_version_still_loads(monkeypatch):
    import pickle

    from sb3_prodvi.common.buffers import UniformReplayBuffer

    buf = LAPReplayBuffer(100, OBS, ACT, device="cpu")
    fill(buf, 30)
    buf.sample(8)
    buf.update_priorities(np.linspace(1.0, 3.0, 8))
    for cls in (UniformReplayBuffer, SumTree):  # as they pickled before
        monkeypatch.setattr(cls, "__getstate__", lambda self: self.__dict__.copy())
    data = pickle.dumps(buf)
    monkeypatch.undo()
    loaded = pickle.loads(data)
    for name, want in _arrays(buf).items():
        assert np.array_equal(_arrays(loaded)[name], want), name
