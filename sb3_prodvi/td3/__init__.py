from sb3_prodvi.td3.policies import MlpPolicy, ProDVITD3Policy
from sb3_prodvi.td3.td3 import ProDVITD3

__all__ = ["MlpPolicy", "ProDVITD3", "ProDVITD3Policy"]
