"""The account of one distillation: :class:`PretrainReport` (saved in ``prior_info`` and in cache entries)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["PretrainReport"]


@dataclass
class PretrainReport:
    """What a distillation did (:func:`~sb3_prodvi.distill.pretrain.distil_prior`,
    :func:`~sb3_prodvi.distill.training.pretrained_modules`); :meth:`summary` is the json-able
    part (``prior_info["report"]``), ``dataclasses.asdict`` what a cache entry keeps."""

    n_requested: int
    n_used: int
    n_failed: int
    epochs: int
    final_loss: float  # mean MSE over the last epoch
    seconds: float
    cache_hit: bool
    cache_path: str | None
    shrink_alpha: float  # 1.0 for the pre-shrink modules (pretrain_state_action_modules, the cache)
    seed: int
    target_mean: list[float] = field(default_factory=list)
    target_std: list[float] = field(default_factory=list)
    n_constant_dims: int = 0
    in_memory: bool = True
    sandbox_mode: str = ""
    errors: list[str] = field(default_factory=list)

    @property
    def samples_per_second(self) -> float:
        """Pretraining throughput (samples x epochs per second); 0 on a cache hit."""
        return 0.0 if self.cache_hit else self.n_used * self.epochs / max(self.seconds, 1e-9)

    @classmethod
    def from_cache_entry(cls, entry: dict[str, Any], path: Path) -> PretrainReport:
        """The report saved in a cache entry, as a cache hit at ``path``."""
        entry = dict(entry)
        if "alpha" in entry:  # written before issue 16, when the shrink coefficient was named alpha
            entry["shrink_alpha"] = entry.pop("alpha")
        return cls(**{**entry, "cache_hit": True, "cache_path": str(path)})

    def summary(self) -> dict[str, Any]:
        data = asdict(self)
        data["target_mean_range"] = [min(self.target_mean, default=0.0), max(self.target_mean, default=0.0)]
        data["target_std_range"] = [min(self.target_std, default=0.0), max(self.target_std, default=0.0)]
        return data
