from sb3_prodvi.sac.policies import MlpPolicy, ProDVISACPolicy
from sb3_prodvi.sac.sac import ProDVISAC

__all__ = ["MlpPolicy", "ProDVISAC", "ProDVISACPolicy"]
