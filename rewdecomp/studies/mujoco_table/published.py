"""The figures our MuJoCo tables are compared with, and the metrics they report."""

from __future__ import annotations

#: The paper's MuJoCo table (gym v3 envs, mean +- std over 10 runs, best average test return
#: within 1M steps), from ../shared/ANCHORS.md.
PAPER = {
    "ddpg": {
        "Hopper": (3476.5, 98.0),
        "Walker2d": (2398.5, 1169.7),
        "HalfCheetah": (12422.9, 620.4),
    },
    "mhddpg": {
        "Hopper": (3539.3, 23.9),
        "Walker2d": (3162.0, 1263.8),
        "HalfCheetah": (12748.9, 501.8),
    },
    "hdpg": {
        "Hopper": (3600.4, 30.5),
        "Walker2d": (3217.5, 1144.8),
        "HalfCheetah": (12895.3, 528.1),
    },
    "ppo": {
        "Hopper": (2609.3, 700.8),
        "Walker2d": (3588.5, 756.6),
        "HalfCheetah": (5783.9, 1244.0),
    },
    "hdppo": {
        "Hopper": (3263.5, 367.8),
        "Walker2d": (4688.0, 220.1),
        "HalfCheetah": (6165.2, 150.4),
    },
}
#: Tianshou's published figures (same metric and envs, 1M steps, 10 seeds; ../shared/ANCHORS.md)
#: for the algorithms the paper's table has no row for; tables mark them "(tianshou)".
PUBLISHED = {
    "td3": {
        "Hopper": (3472.2, 116.8),
        "Walker2d": (3982.4, 274.5),
        "HalfCheetah": (10201.2, 772.8),
    },
    "sac": {
        "Hopper": (3542.2, 51.5),
        "Walker2d": (5007.0, 251.5),
        "HalfCheetah": (12138.8, 1049.3),
    },
}
METRICS = {"best_return": "best average test return", "final_return": "final test return"}
