"""Reference-score normalisation against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_prodvi.scores import REFERENCE_SCORES, normalized_score, reference_scores

#: The paper's table "Reference scores" (appendix, label tab:deepTD3), copied by hand:
#: Environment, Random, Deep-TD3, Deep-SAC (the deep agents measured at 1M environment steps).
PAPER_TABLE = {
    "Ant-v5": (-0.6, 3908.0, 5979.0),
    "Humanoid-v5": (92.2, 2897.0, 4958.0),
    "HalfCheetah-v5": (-265.0, 13528.0, 14824.0),
    "Hopper-v5": (25.1, 3009.0, 2926.0),
    "Walker2d-v5": (5.1, 4831.0, 3640.0),
}


def test_table_matches_paper():
    assert {env: tuple(ref) for env, ref in REFERENCE_SCORES.items()} == PAPER_TABLE
    assert {env: tuple(reference_scores(env)) for env in PAPER_TABLE} == PAPER_TABLE


def test_scalar_hand_computed():
    # Hopper, Deep-TD3: (1517.05 - 25.1) / (3009 - 25.1) = 1491.95 / 2983.9 = 0.5
    assert normalized_score("Hopper-v5", 1517.05) == pytest.approx(0.5)
    # HalfCheetah, Deep-SAC: (14824 - (-265)) / (14824 + 265) = 1; random -> 0
    assert normalized_score("HalfCheetah-v5", 14824.0, reference="deep_sac") == pytest.approx(1.0)
    assert normalized_score("HalfCheetah-v5", -265.0, reference="deep_sac") == 0.0
    # Ant, Deep-TD3: (0 + 0.6) / (3908 + 0.6) = 0.6 / 3908.6
    assert normalized_score("Ant-v5", 0.0) == pytest.approx(0.6 / 3908.6)
    assert isinstance(normalized_score("Walker2d-v5", 100), float)


def test_array():
    returns = np.array([[92.2, 2897.0], [4958.0, 2525.1]])
    td3 = normalized_score("Humanoid-v5", returns)
    np.testing.assert_allclose(td3, [[0.0, 1.0], [(4958 - 92.2) / (2897 - 92.2), (2525.1 - 92.2) / 2804.8]])
    sac = normalized_score("Humanoid-v5", [92.2, 4958.0], reference="deep_sac")
    np.testing.assert_allclose(sac, [0.0, 1.0])
    assert td3.shape == (2, 2)


def test_dmc_returns_are_raw():
    assert normalized_score("dm_control/dog-run-v0", 414.0) == 414.0
    np.testing.assert_array_equal(normalized_score("dm_control/humanoid-run-v0", [1, 2]), [1.0, 2.0])


def test_errors():
    with pytest.raises(ValueError, match="Hopper-v5"):
        normalized_score("Hopper-v4", 1.0)
    with pytest.raises(ValueError, match="deep_td3"):
        normalized_score("Hopper-v5", 1.0, reference="td3")
    with pytest.raises(ValueError, match="reference"):
        normalized_score("dm_control/dog-run-v0", 1.0, reference="nope")
