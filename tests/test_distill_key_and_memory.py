"""Issue 7, items 6 and 7: the pretraining cache is keyed by what runs, a hand call records the
model's origin, and the synthetic data's memory does not grow with N."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import torch as th

from sb3_prodvi import ProDVITD3, load_prior, make_env, pretrain_from_prior
from sb3_prodvi.distill import DistillConfig, block_rows_for
from sb3_prodvi.hyperparams import SANDBOX
from tests.conftest import TINY

N = 3000


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def tiny_td3():
    return ProDVITD3("MlpPolicy", make_env("Hopper-v5"), seed=5, learning_starts=50, policy_kwargs=dict(TINY))


def distil(prior, **kwargs):
    return pretrain_from_prior(tiny_td3(), prior, n_synthetic=N, epochs=1, progress=False, **kwargs)


def test_same_prior_and_settings_hit_the_cache(cache):
    prior = load_prior("Hopper-v5")
    first, second = distil(prior), distil(load_prior("Hopper-v5"))
    assert not first.cache_hit and second.cache_hit and second.cache_path == first.cache_path


def test_a_replaced_program_misses_the_cache_and_runs_the_new_program(cache):
    prior = load_prior("Hopper-v5")
    first = distil(prior)
    changed = load_prior("Hopper-v5")
    changed.source = changed.source + "\n\nUNUSED_CONSTANT = 1.0\n"  # meta.json's hash is unchanged
    assert changed.content_hash == prior.content_hash
    second = distil(changed)
    assert not second.cache_hit and second.cache_path != first.cache_path
    # a program with other outputs gives other targets: the cache did not hand back the old ones
    scaled = load_prior("Hopper-v5")
    scaled.source = scaled.source.replace("def do_simulation(", "def _original_do_simulation(", 1) + (
        "\n\ndef do_simulation(observation, action):\n    return 3.0 * _original_do_simulation(observation, action) + 1.0\n"
    )
    third = distil(scaled)
    assert not third.cache_hit
    assert not np.allclose(third.target_mean, first.target_mean)


def _narrowed(prior):
    """The prior with half its action bounds (meta.json's content hash unchanged)."""
    prior.meta = {
        **prior.meta,
        "action_low": [0.5 * x for x in prior.meta["action_low"]],
        "action_high": [0.5 * x for x in prior.meta["action_high"]],
    }
    return prior


def test_changed_action_bounds_miss_the_cache(cache):
    first = distil(load_prior("Hopper-v5"))
    narrow = _narrowed(load_prior("Hopper-v5"))
    assert narrow.content_hash == load_prior("Hopper-v5").content_hash and narrow.action_high[0] == 0.5
    with pytest.warns(UserWarning, match="action bounds"):
        second = distil(narrow)
    assert not second.cache_hit and second.cache_path != first.cache_path
    # and the same narrowed prior again is a hit
    with pytest.warns(UserWarning, match="action bounds"):
        assert distil(_narrowed(load_prior("Hopper-v5"))).cache_hit


def test_a_changed_description_misses_the_cache(cache):
    first = distil(load_prior("Hopper-v5"))
    other = load_prior("Hopper-v5")
    other.description = other.description + "\n# edited\n"
    assert not distil(other).cache_hit and first.cache_path


def test_the_key_leaves_out_what_does_not_change_the_weights(cache):
    """shrink_alpha is applied after the cache, the sandbox's settings (wall clock, workers) change
    whether a prior runs, not what it computes: neither is in the key."""
    first = distil(load_prior("Hopper-v5"), shrink_alpha=0.5)
    slower = dataclasses.replace(SANDBOX, sandbox_timeout_s=SANDBOX.sandbox_timeout_s * 2, memory_mb=1024)
    second = distil(load_prior("Hopper-v5"), shrink_alpha=0.9, sandbox=slower, n_workers=1)
    assert not first.cache_hit and second.cache_hit and second.cache_path == first.cache_path
    assert (first.shrink_alpha, second.shrink_alpha) == (0.5, 0.9)


def test_an_entry_written_before_issue_16_is_still_a_hit(cache):
    """Its report names the shrink coefficient ``alpha``: it loads, as ``shrink_alpha``."""
    first = distil(load_prior("Hopper-v5"))
    entry = th.load(first.cache_path, weights_only=True)
    entry["report"]["alpha"] = entry["report"].pop("shrink_alpha")
    th.save(entry, first.cache_path)
    again = distil(load_prior("Hopper-v5"), shrink_alpha=0.3)
    assert again.cache_hit and again.shrink_alpha == 0.3 and again.final_loss == first.final_loss


def test_the_key_of_the_default_settings_is_what_it_was():
    """Cache entries written before issue 16 stay valid: the fields of the format-2 key, with the
    DistillConfig field names they had (``chunk_bytes``) and the empty ``sandbox`` entry."""
    from sb3_prodvi.distill.cache import pretraining_fields

    fields = pretraining_fields(
        "src", "", 11, 3, 450, 450, DistillConfig(), (-np.ones(3), np.ones(3)), (-np.ones(3), np.ones(3))
    )
    assert fields["format"] == 2 and fields["sandbox"] == {}
    assert sorted(fields["config"]) == [
        "batch_size",
        "chunk_bytes",
        "epochs",
        "learning_rate",
        "max_ram_bytes",
        "n_synthetic",
        "obs_clip",
        "seed",
        "weight_decay",
    ]
    assert fields["config"]["obs_clip"] == 10.0 and fields["config"]["chunk_bytes"] == 64 << 20


def test_the_key_covers_the_torch_version(cache, monkeypatch):
    first = distil(load_prior("Hopper-v5"))
    monkeypatch.setattr(th, "__version__", "0.0.0-other")
    assert not distil(load_prior("Hopper-v5")).cache_hit and first.cache_path


def test_a_hand_call_sets_prior_info_and_it_is_saved(cache, tmp_path):
    model = tiny_td3()
    assert model.prior_info is None
    prior = load_prior("Hopper-v5")
    report = pretrain_from_prior(model, prior, n_synthetic=N, epochs=1, shrink_alpha=0.8, seed=3, progress=False)
    info = model.prior_info
    assert info["env_id"] == "Hopper-v5" and info["k"] == 1 and info["content_hash"] == prior.content_hash
    assert info["kwargs"]["shrink_alpha"] == 0.8 and info["kwargs"]["seed"] == 3 and info["kwargs"]["n_synthetic"] == N
    assert info["report"]["n_used"] == report.n_used == N
    model.save(tmp_path / "m.zip")
    loaded = ProDVITD3.load(tmp_path / "m.zip", env=make_env("Hopper-v5"))
    assert loaded.prior_info == info


def test_distill_config_validates_and_is_what_the_key_holds():
    with pytest.raises(ValueError, match="n_synthetic"):
        DistillConfig(n_synthetic=0)
    with pytest.raises(ValueError, match="learning_rate"):
        DistillConfig(learning_rate=float("nan"))
    config = DistillConfig(n_synthetic=10, seed=2)
    assert dataclasses.asdict(config)["seed"] == 2 and dataclasses.replace(config, seed=3) != config


def test_blocks_are_sized_by_bytes():
    assert block_rows_for(11, 3) == 262_144  # Hopper: capped, as before
    humanoid = block_rows_for(348, 17)
    assert 5_000 < humanoid < 20_000 and humanoid * (2 * 348 + 17) * 8 <= 64 << 20
    assert block_rows_for(348, 17, block_bytes=1) == 1


_PEAK = """
import sys
import numpy as np
import dataclasses
from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import PriorSandbox
from sb3_prodvi.distill.synthetic import SyntheticTransitions
n, max_ram = int(sys.argv[1]), int(sys.argv[2])
OBS, ACT = 348, 17  # Humanoid-v5's sizes
src = ("import numpy as np\\ndef do_simulation(observation, action):\\n"
       "    return 0.5 * np.tanh(np.asarray(observation, dtype=np.float64))\\n")
with PriorSandbox(src, OBS, ACT, n_workers=1, settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=60)) as sb:
    data = SyntheticTransitions(sb, n, 0, -np.ones(ACT), np.ones(ACT), max_ram_bytes=max_ram)
    data.fit_statistics()
    for i in range(data.n_blocks):
        obs, act, target = data.block(i)
        del obs, act, target
    assert data.n_used == n
# VmHWM, not ru_maxrss: the latter keeps the pre-exec RSS of the forked (large) pytest process
hwm = next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(hwm, data.in_memory)
"""


def _peak_rss(n: int, max_ram: int) -> tuple[int, bool]:
    out = subprocess.run([sys.executable, "-c", _PEAK, str(n), str(max_ram)], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    peak, in_memory = out.stdout.split()
    return int(peak), in_memory == "True"


def test_synthetic_data_memory_is_flat_in_n_for_a_humanoid_sized_prior():
    """Regenerated per epoch (N beyond the RAM budget): 10x the rows, the same peak (the old
    262,144-row blocks held ~1 GB at 100k Humanoid rows)."""
    small, _ = _peak_rss(10_000, 0)
    large, in_memory = _peak_rss(100_000, 0)
    assert not in_memory
    assert large - small < 64 << 20, (small, large)
    assert large < 512 << 20, large
    kept, in_memory = _peak_rss(100_000, 512 << 20)  # kept in RAM: the float32 targets only
    assert in_memory and kept - large < 100_000 * 348 * 4 + (64 << 20), (large, kept)


def test_a_changed_cap_on_rows_per_block_is_in_the_key(monkeypatch):
    """SYNTHETIC.max_block_rows decides which rows a seed gives (blocks are seeded by index): a changed cap
    that changes the rows per block changes the key; the default keeps the format-2 key."""
    from sb3_prodvi import hyperparams
    from sb3_prodvi.distill import cache, synthetic
    from sb3_prodvi.distill.cache import pretraining_fields

    def key() -> dict:
        return pretraining_fields(
            "src", "", 11, 3, 450, 450, DistillConfig(), (-np.ones(3), np.ones(3)), (-np.ones(3), np.ones(3))
        )

    assert "block_rows" not in key()  # 64 MiB blocks of Hopper's dims: capped at 262,144 rows
    smaller = dataclasses.replace(hyperparams.SYNTHETIC, max_block_rows=100_000)
    monkeypatch.setattr(synthetic, "SYNTHETIC", smaller)
    assert key()["block_rows"] == 100_000 and cache.CACHE_FORMAT == 2
