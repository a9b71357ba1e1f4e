"""The paper's per-task results, as data: what ``prodvi report`` puts beside ours.

Source: the ProDVI paper (``prodvi.tex``, "Complete Results"), five tables, each entry the mean
raw episode return over 5 seeds with a 95% bootstrap CI, at 0.25M / 0.5M / 1M env steps
(DMC: 0.25M / 0.5M):

* ``full_gym_result``: Gym -v5, AnonMethod (TD3 family) w/o Aux, w/o Aux + ProDVI, AnonMethod,
  AnonMethod + ProDVI;
* ``full_dmc_result``: the same on DMControl dog/humanoid;
* ``sac_gym``: the SAC family (AnonMethod-SAC) on Gym;
* ``robustness_gym_full`` / ``robustness_dmc_full``: AnonMethod + ProDVI with Dynamics Priors #2, #3.

Variants are named as ``prodvi sweep`` names them: ``noaux`` (w/o Aux), ``noaux+prodvi``,
``backbone`` (AnonMethod), ``backbone+prodvi`` (prior #1), ``backbone+prodvi#2`` / ``#3``.
The rows below were parsed from the paper's LaTeX and checked against it by
``tests/test_paper_results.py``.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["PAPER_BUDGETS", "PAPER_SOURCE", "PaperCell", "paper_cell", "paper_cells"]

PAPER_SOURCE = "ProDVI paper, Complete Results (tables full_gym_result, full_dmc_result, sac_gym, robustness_*_full)"
PAPER_BUDGETS = (250_000, 500_000, 1_000_000)


class PaperCell(NamedTuple):
    """One entry of the paper's tables: mean raw return over 5 seeds and its 95% bootstrap CI."""

    family: str  # td3 | sac
    table: str  # the paper's table label
    variant: str
    env_id: str
    budget: int  # env steps
    mean: float
    lo: float
    hi: float


# family,table,variant,env_id,budget,mean,lo,hi
_ROWS = """\
td3,full_gym_result,noaux,Ant-v5,250000,3472,2495,4519
td3,full_gym_result,noaux+prodvi,Ant-v5,250000,5867,5303,6376
td3,full_gym_result,backbone,Ant-v5,250000,4621,3331,5911
td3,full_gym_result,backbone+prodvi,Ant-v5,250000,5662,4521,6417
td3,full_gym_result,noaux,HalfCheetah-v5,250000,11799,11424,12218
td3,full_gym_result,noaux+prodvi,HalfCheetah-v5,250000,12412,12178,12620
td3,full_gym_result,backbone,HalfCheetah-v5,250000,12330,11811,12738
td3,full_gym_result,backbone+prodvi,HalfCheetah-v5,250000,12619,12395,12913
td3,full_gym_result,noaux,Hopper-v5,250000,1193,880,1660
td3,full_gym_result,noaux+prodvi,Hopper-v5,250000,2372,1693,3091
td3,full_gym_result,backbone,Hopper-v5,250000,1550,1060,2040
td3,full_gym_result,backbone+prodvi,Hopper-v5,250000,2883,1574,3364
td3,full_gym_result,noaux,Humanoid-v5,250000,4578,3575,5794
td3,full_gym_result,noaux+prodvi,Humanoid-v5,250000,6178,5608,6719
td3,full_gym_result,backbone,Humanoid-v5,250000,6281,4952,7254
td3,full_gym_result,backbone+prodvi,Humanoid-v5,250000,7109,6556,7569
td3,full_gym_result,noaux,Walker2d-v5,250000,2942,2209,3676
td3,full_gym_result,noaux+prodvi,Walker2d-v5,250000,3018,2030,3943
td3,full_gym_result,backbone,Walker2d-v5,250000,2199,1590,3181
td3,full_gym_result,backbone+prodvi,Walker2d-v5,250000,4001,3256,4946
td3,full_gym_result,noaux,Ant-v5,500000,5868,5290,6420
td3,full_gym_result,noaux+prodvi,Ant-v5,500000,6765,6032,7310
td3,full_gym_result,backbone,Ant-v5,500000,5610,3504,7142
td3,full_gym_result,backbone+prodvi,Ant-v5,500000,7317,6866,7700
td3,full_gym_result,noaux,HalfCheetah-v5,500000,13774,13447,14213
td3,full_gym_result,noaux+prodvi,HalfCheetah-v5,500000,14114,13824,14426
td3,full_gym_result,backbone,HalfCheetah-v5,500000,14387,14084,14751
td3,full_gym_result,backbone+prodvi,HalfCheetah-v5,500000,15874,14112,16541
td3,full_gym_result,noaux,Hopper-v5,500000,1897,1379,2645
td3,full_gym_result,noaux+prodvi,Hopper-v5,500000,2116,1598,2846
td3,full_gym_result,backbone,Hopper-v5,500000,1874,1776,1990
td3,full_gym_result,backbone+prodvi,Hopper-v5,500000,2419,1607,3231
td3,full_gym_result,noaux,Humanoid-v5,500000,7810,7307,8313
td3,full_gym_result,noaux+prodvi,Humanoid-v5,500000,9107,8909,9260
td3,full_gym_result,backbone,Humanoid-v5,500000,9201,8921,9455
td3,full_gym_result,backbone+prodvi,Humanoid-v5,500000,9039,8555,9484
td3,full_gym_result,noaux,Walker2d-v5,500000,4384,4024,4733
td3,full_gym_result,noaux+prodvi,Walker2d-v5,500000,5928,5316,6498
td3,full_gym_result,backbone,Walker2d-v5,500000,4169,2339,5458
td3,full_gym_result,backbone+prodvi,Walker2d-v5,500000,5967,5544,6389
td3,full_gym_result,noaux,Ant-v5,1000000,6745,5862,7453
td3,full_gym_result,noaux+prodvi,Ant-v5,1000000,7804,7527,7978
td3,full_gym_result,backbone,Ant-v5,1000000,8006,7552,8454
td3,full_gym_result,backbone+prodvi,Ant-v5,1000000,8369,7562,9177
td3,full_gym_result,noaux,HalfCheetah-v5,1000000,16597,16336,16859
td3,full_gym_result,noaux+prodvi,HalfCheetah-v5,1000000,16587,16435,16870
td3,full_gym_result,backbone,HalfCheetah-v5,1000000,16794,16622,17038
td3,full_gym_result,backbone+prodvi,HalfCheetah-v5,1000000,17098,16806,17391
td3,full_gym_result,noaux,Hopper-v5,1000000,1701,1582,1861
td3,full_gym_result,noaux+prodvi,Hopper-v5,1000000,2431,1589,2933
td3,full_gym_result,backbone,Hopper-v5,1000000,2477,2207,2883
td3,full_gym_result,backbone+prodvi,Hopper-v5,1000000,2758,2103,3414
td3,full_gym_result,noaux,Humanoid-v5,1000000,9259,8853,9665
td3,full_gym_result,noaux+prodvi,Humanoid-v5,1000000,9986,9585,10369
td3,full_gym_result,backbone,Humanoid-v5,1000000,10022,9919,10141
td3,full_gym_result,backbone+prodvi,Humanoid-v5,1000000,10118,9574,10410
td3,full_gym_result,noaux,Walker2d-v5,1000000,4653,3318,5747
td3,full_gym_result,noaux+prodvi,Walker2d-v5,1000000,6101,4948,7058
td3,full_gym_result,backbone,Walker2d-v5,1000000,6048,5274,6724
td3,full_gym_result,backbone+prodvi,Walker2d-v5,1000000,6457,6096,6830
td3,full_dmc_result,noaux,dm_control/dog-run-v0,250000,207,166,259
td3,full_dmc_result,noaux+prodvi,dm_control/dog-run-v0,250000,222,193,262
td3,full_dmc_result,backbone,dm_control/dog-run-v0,250000,170,161,181
td3,full_dmc_result,backbone+prodvi,dm_control/dog-run-v0,250000,162,154,170
td3,full_dmc_result,noaux,dm_control/dog-stand-v0,250000,885,861,905
td3,full_dmc_result,noaux+prodvi,dm_control/dog-stand-v0,250000,869,818,909
td3,full_dmc_result,backbone,dm_control/dog-stand-v0,250000,862,842,882
td3,full_dmc_result,backbone+prodvi,dm_control/dog-stand-v0,250000,938,919,953
td3,full_dmc_result,noaux,dm_control/dog-trot-v0,250000,254,210,297
td3,full_dmc_result,noaux+prodvi,dm_control/dog-trot-v0,250000,230,178,279
td3,full_dmc_result,backbone,dm_control/dog-trot-v0,250000,250,225,276
td3,full_dmc_result,backbone+prodvi,dm_control/dog-trot-v0,250000,224,198,251
td3,full_dmc_result,noaux,dm_control/dog-walk-v0,250000,354,318,396
td3,full_dmc_result,noaux+prodvi,dm_control/dog-walk-v0,250000,483,411,563
td3,full_dmc_result,backbone,dm_control/dog-walk-v0,250000,344,255,679
td3,full_dmc_result,backbone+prodvi,dm_control/dog-walk-v0,250000,546,451,900
td3,full_dmc_result,noaux,dm_control/humanoid-run-v0,250000,78,37,109
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-run-v0,250000,96,48,128
td3,full_dmc_result,backbone,dm_control/humanoid-run-v0,250000,113,109,117
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-run-v0,250000,123,119,128
td3,full_dmc_result,noaux,dm_control/humanoid-stand-v0,250000,372,323,421
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-stand-v0,250000,536,390,686
td3,full_dmc_result,backbone,dm_control/humanoid-stand-v0,250000,556,463,691
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-stand-v0,250000,549,516,574
td3,full_dmc_result,noaux,dm_control/humanoid-walk-v0,250000,361,305,425
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-walk-v0,250000,338,162,453
td3,full_dmc_result,backbone,dm_control/humanoid-walk-v0,250000,459,435,483
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-walk-v0,250000,491,465,524
td3,full_dmc_result,noaux,dm_control/dog-run-v0,500000,414,346,481
td3,full_dmc_result,noaux+prodvi,dm_control/dog-run-v0,500000,426,361,491
td3,full_dmc_result,backbone,dm_control/dog-run-v0,500000,296,273,316
td3,full_dmc_result,backbone+prodvi,dm_control/dog-run-v0,500000,336,294,396
td3,full_dmc_result,noaux,dm_control/dog-stand-v0,500000,936,903,962
td3,full_dmc_result,noaux+prodvi,dm_control/dog-stand-v0,500000,956,937,971
td3,full_dmc_result,backbone,dm_control/dog-stand-v0,500000,933,924,943
td3,full_dmc_result,backbone+prodvi,dm_control/dog-stand-v0,500000,964,960,972
td3,full_dmc_result,noaux,dm_control/dog-trot-v0,500000,582,479,695
td3,full_dmc_result,noaux+prodvi,dm_control/dog-trot-v0,500000,589,429,748
td3,full_dmc_result,backbone,dm_control/dog-trot-v0,500000,738,605,818
td3,full_dmc_result,backbone+prodvi,dm_control/dog-trot-v0,500000,706,597,787
td3,full_dmc_result,noaux,dm_control/dog-walk-v0,500000,813,755,854
td3,full_dmc_result,noaux+prodvi,dm_control/dog-walk-v0,500000,865,847,886
td3,full_dmc_result,backbone,dm_control/dog-walk-v0,500000,803,710,866
td3,full_dmc_result,backbone+prodvi,dm_control/dog-walk-v0,500000,886,866,900
td3,full_dmc_result,noaux,dm_control/humanoid-run-v0,500000,147,140,156
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-run-v0,500000,154,146,162
td3,full_dmc_result,backbone,dm_control/humanoid-run-v0,500000,172,161,189
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-run-v0,500000,170,162,181
td3,full_dmc_result,noaux,dm_control/humanoid-stand-v0,500000,728,632,824
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-stand-v0,500000,782,656,881
td3,full_dmc_result,backbone,dm_control/humanoid-stand-v0,500000,836,735,897
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-stand-v0,500000,856,815,898
td3,full_dmc_result,noaux,dm_control/humanoid-walk-v0,500000,504,481,531
td3,full_dmc_result,noaux+prodvi,dm_control/humanoid-walk-v0,500000,565,495,696
td3,full_dmc_result,backbone,dm_control/humanoid-walk-v0,500000,615,598,630
td3,full_dmc_result,backbone+prodvi,dm_control/humanoid-walk-v0,500000,601,575,623
sac,sac_gym,noaux,Ant-v5,250000,2375,936,3838
sac,sac_gym,noaux+prodvi,Ant-v5,250000,5069,4132,5927
sac,sac_gym,backbone,Ant-v5,250000,4855,4451,5281
sac,sac_gym,backbone+prodvi,Ant-v5,250000,5106,3783,6429
sac,sac_gym,noaux,HalfCheetah-v5,250000,10813,10110,11282
sac,sac_gym,noaux+prodvi,HalfCheetah-v5,250000,10751,9858,11634
sac,sac_gym,backbone,HalfCheetah-v5,250000,10613,9756,11532
sac,sac_gym,backbone+prodvi,HalfCheetah-v5,250000,12118,11790,12460
sac,sac_gym,noaux,Hopper-v5,250000,1973,1235,2734
sac,sac_gym,noaux+prodvi,Hopper-v5,250000,2253,1533,2977
sac,sac_gym,backbone,Hopper-v5,250000,1952,1466,2641
sac,sac_gym,backbone+prodvi,Hopper-v5,250000,2326,1606,3046
sac,sac_gym,noaux,Humanoid-v5,250000,1624,786,2462
sac,sac_gym,noaux+prodvi,Humanoid-v5,250000,1858,1212,2641
sac,sac_gym,backbone,Humanoid-v5,250000,2435,1373,3765
sac,sac_gym,backbone+prodvi,Humanoid-v5,250000,6769,4342,8400
sac,sac_gym,noaux,Walker2d-v5,250000,2190,786,3618
sac,sac_gym,noaux+prodvi,Walker2d-v5,250000,2515,1954,3141
sac,sac_gym,backbone,Walker2d-v5,250000,1550,428,2673
sac,sac_gym,backbone+prodvi,Walker2d-v5,250000,3783,2017,5089
sac,sac_gym,noaux,Ant-v5,500000,5394,4011,6421
sac,sac_gym,noaux+prodvi,Ant-v5,500000,6551,5830,7040
sac,sac_gym,backbone,Ant-v5,500000,6689,5770,7258
sac,sac_gym,backbone+prodvi,Ant-v5,500000,6775,6129,7363
sac,sac_gym,noaux,HalfCheetah-v5,500000,12739,12142,13256
sac,sac_gym,noaux+prodvi,HalfCheetah-v5,500000,13292,12603,14099
sac,sac_gym,backbone,HalfCheetah-v5,500000,12901,12296,13396
sac,sac_gym,backbone+prodvi,HalfCheetah-v5,500000,14248,13266,15231
sac,sac_gym,noaux,Hopper-v5,500000,2953,1970,3745
sac,sac_gym,noaux+prodvi,Hopper-v5,500000,2658,1937,3313
sac,sac_gym,backbone,Hopper-v5,500000,2115,1567,2889
sac,sac_gym,backbone+prodvi,Hopper-v5,500000,2520,1864,3327
sac,sac_gym,noaux,Humanoid-v5,500000,6071,3794,7940
sac,sac_gym,noaux+prodvi,Humanoid-v5,500000,5605,2460,8750
sac,sac_gym,backbone,Humanoid-v5,500000,5705,3355,7373
sac,sac_gym,backbone+prodvi,Humanoid-v5,500000,7991,6225,9758
sac,sac_gym,noaux,Walker2d-v5,500000,3282,2378,4179
sac,sac_gym,noaux+prodvi,Walker2d-v5,500000,4172,2995,5436
sac,sac_gym,backbone,Walker2d-v5,500000,3102,2454,3698
sac,sac_gym,backbone+prodvi,Walker2d-v5,500000,4684,3534,5834
sac,sac_gym,noaux,Ant-v5,1000000,5733,3992,7425
sac,sac_gym,noaux+prodvi,Ant-v5,1000000,7620,7396,7828
sac,sac_gym,backbone,Ant-v5,1000000,7544,6854,7965
sac,sac_gym,backbone+prodvi,Ant-v5,1000000,7441,6144,8234
sac,sac_gym,noaux,HalfCheetah-v5,1000000,15861,15580,16143
sac,sac_gym,noaux+prodvi,HalfCheetah-v5,1000000,15895,15270,16407
sac,sac_gym,backbone,HalfCheetah-v5,1000000,15759,15356,16133
sac,sac_gym,backbone+prodvi,HalfCheetah-v5,1000000,16512,16305,16707
sac,sac_gym,noaux,Hopper-v5,1000000,2509,2064,2990
sac,sac_gym,noaux+prodvi,Hopper-v5,1000000,2332,1950,2771
sac,sac_gym,backbone,Hopper-v5,1000000,2165,1727,2621
sac,sac_gym,backbone+prodvi,Hopper-v5,1000000,2639,1979,3358
sac,sac_gym,noaux,Humanoid-v5,1000000,7364,4798,8968
sac,sac_gym,noaux+prodvi,Humanoid-v5,1000000,6707,3833,8964
sac,sac_gym,backbone,Humanoid-v5,1000000,8120,7248,9140
sac,sac_gym,backbone+prodvi,Humanoid-v5,1000000,8043,6539,9464
sac,sac_gym,noaux,Walker2d-v5,1000000,4062,2669,5482
sac,sac_gym,noaux+prodvi,Walker2d-v5,1000000,5445,4783,6108
sac,sac_gym,backbone,Walker2d-v5,1000000,6047,5355,6604
sac,sac_gym,backbone+prodvi,Walker2d-v5,1000000,6592,5212,7972
td3,robustness_gym_full,backbone+prodvi#2,Ant-v5,250000,5129,4258,5920
td3,robustness_gym_full,backbone+prodvi#3,Ant-v5,250000,4674,3442,5771
td3,robustness_gym_full,backbone+prodvi#2,HalfCheetah-v5,250000,12466,12129,12803
td3,robustness_gym_full,backbone+prodvi#3,HalfCheetah-v5,250000,12525,12257,12957
td3,robustness_gym_full,backbone+prodvi#2,Hopper-v5,250000,2239,1435,3042
td3,robustness_gym_full,backbone+prodvi#3,Hopper-v5,250000,2324,1594,3053
td3,robustness_gym_full,backbone+prodvi#2,Humanoid-v5,250000,6684,5458,7799
td3,robustness_gym_full,backbone+prodvi#3,Humanoid-v5,250000,7056,6428,7683
td3,robustness_gym_full,backbone+prodvi#2,Walker2d-v5,250000,3034,2055,4013
td3,robustness_gym_full,backbone+prodvi#3,Walker2d-v5,250000,4027,2771,5088
td3,robustness_gym_full,backbone+prodvi#2,Ant-v5,500000,7103,6211,7601
td3,robustness_gym_full,backbone+prodvi#3,Ant-v5,500000,6403,5423,7398
td3,robustness_gym_full,backbone+prodvi#2,HalfCheetah-v5,500000,14244,13691,14797
td3,robustness_gym_full,backbone+prodvi#3,HalfCheetah-v5,500000,13569,12475,14464
td3,robustness_gym_full,backbone+prodvi#2,Hopper-v5,500000,2781,2216,3344
td3,robustness_gym_full,backbone+prodvi#3,Hopper-v5,500000,2500,1711,3174
td3,robustness_gym_full,backbone+prodvi#2,Humanoid-v5,500000,9091,8846,9343
td3,robustness_gym_full,backbone+prodvi#3,Humanoid-v5,500000,9418,9075,9695
td3,robustness_gym_full,backbone+prodvi#2,Walker2d-v5,500000,4388,2969,5816
td3,robustness_gym_full,backbone+prodvi#3,Walker2d-v5,500000,5390,4203,6422
td3,robustness_gym_full,backbone+prodvi#2,Ant-v5,1000000,8493,8002,8982
td3,robustness_gym_full,backbone+prodvi#3,Ant-v5,1000000,7801,7340,8146
td3,robustness_gym_full,backbone+prodvi#2,HalfCheetah-v5,1000000,16836,16512,17160
td3,robustness_gym_full,backbone+prodvi#3,HalfCheetah-v5,1000000,17057,16930,17133
td3,robustness_gym_full,backbone+prodvi#2,Hopper-v5,1000000,2710,2068,3351
td3,robustness_gym_full,backbone+prodvi#3,Hopper-v5,1000000,2385,1931,2843
td3,robustness_gym_full,backbone+prodvi#2,Humanoid-v5,1000000,10194,10032,10347
td3,robustness_gym_full,backbone+prodvi#3,Humanoid-v5,1000000,10362,10266,10459
td3,robustness_gym_full,backbone+prodvi#2,Walker2d-v5,1000000,5738,4857,6294
td3,robustness_gym_full,backbone+prodvi#3,Walker2d-v5,1000000,6558,5994,7207
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-run-v0,250000,182,163,201
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-run-v0,250000,161,152,170
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-stand-v0,250000,852,804,893
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-stand-v0,250000,871,835,902
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-trot-v0,250000,264,233,295
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-trot-v0,250000,302,245,360
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-walk-v0,250000,517,456,587
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-walk-v0,250000,386,329,443
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-run-v0,250000,137,130,142
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-run-v0,250000,130,124,136
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-stand-v0,250000,617,531,717
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-stand-v0,250000,546,455,614
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-walk-v0,250000,495,467,523
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-walk-v0,250000,455,419,493
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-run-v0,500000,392,353,430
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-run-v0,500000,314,257,367
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-stand-v0,500000,952,938,965
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-stand-v0,500000,953,948,959
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-trot-v0,500000,688,578,785
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-trot-v0,500000,763,675,850
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/dog-walk-v0,500000,713,366,888
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/dog-walk-v0,500000,847,817,874
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-run-v0,500000,174,166,181
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-run-v0,500000,198,167,232
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-stand-v0,500000,898,874,913
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-stand-v0,500000,892,877,907
td3,robustness_dmc_full,backbone+prodvi#2,dm_control/humanoid-walk-v0,500000,744,682,812
td3,robustness_dmc_full,backbone+prodvi#3,dm_control/humanoid-walk-v0,500000,598,553,656
"""


def paper_cells() -> list[PaperCell]:
    """Every entry of the five tables."""
    cells = []
    for line in _ROWS.splitlines():
        family, table, variant, env_id, budget, mean, lo, hi = line.split(",")
        cells.append(PaperCell(family, table, variant, env_id, int(budget), float(mean), float(lo), float(hi)))
    return cells


_INDEX = {(c.family, c.env_id, c.variant, c.budget): c for c in paper_cells()}


def paper_cell(family: str, env_id: str, variant: str, budget: float) -> PaperCell | None:
    """The paper's entry for (``td3``/``sac``, task, variant, env steps), or None where it has none."""
    return _INDEX.get((family, env_id, variant, int(budget)))
