"""Deep-TD3 and Deep-SAC: the paper's reference agents, on SB3's TD3 / SAC with deeper SN value nets."""

from __future__ import annotations

from sb3_prodvi.deep.deep_sac import DeepSAC
from sb3_prodvi.deep.deep_td3 import DeepTD3
from sb3_prodvi.deep.policies import DeepSACPolicy, DeepTD3Policy

__all__ = ["DeepSAC", "DeepSACPolicy", "DeepTD3", "DeepTD3Policy"]
