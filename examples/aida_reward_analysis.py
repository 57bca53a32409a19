"""What each AIDA reward variant pays for: reference behaviours and their component returns.

    python examples/aida_reward_analysis.py                # docs/results/aida/reward_analysis.*
    python examples/aida_reward_analysis.py --out /tmp/ra  # elsewhere
    python examples/aida_reward_analysis.py --noise        # docs/results/aida/noise_tolerance.*

Rolls out the stand pose, the ZMP walker with 4, 6 and 9 cm steps, the ZMP walker turning and
sidestepping (beside the straight walk of the same gait) and an early fall for 10 s on
``rewdecomp/AidaWalk-v0`` (the paper's reward as written), on the single changes that lead to v1,
on ``rewdecomp/AidaWalk-v1`` (the walking variant), on ``rewdecomp/AidaWalk-v2`` (the
straight-walking variant) and on ``rewdecomp/AidaWalk-v3`` (the crouch-tolerant variant), and
tabulates each component's return, raw and min-max normalised
(rewdecomp.studies.aida.reward_analysis). The Markdown is generated from the
JSON; tests/test_reward_analysis.py checks both against fresh rollouts.

``--noise`` instead counts how often the stand pose and the ZMP walkers fall in 10 s under the
learners' exploration noises, i.i.d. Gaussian and the paper's Ornstein-Uhlenbeck, at several
scales (rewdecomp.studies.aida.noise_tolerance; 20 seeds per setting, about 5 min on one core).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rewdecomp.studies.aida.noise_tolerance import noise_tolerance, write_tolerance
from rewdecomp.studies.aida.reward_analysis import write_analysis

#: label -> (env id, env kwargs): v0, each change on its own, v1, v2, v3.
VARIANTS = {
    "v0 (the paper as written)": ("rewdecomp/AidaWalk-v0", {}),
    "v0 + step as a velocity": ("rewdecomp/AidaWalk-v0", {"step_reward": "velocity"}),
    "v0 + plans that carry velocity": ("rewdecomp/AidaWalk-v0", {"carry_velocity": True}),
    "v1 (the walking variant)": ("rewdecomp/AidaWalk-v1", {}),
    "v2 (the straight-walking variant)": ("rewdecomp/AidaWalk-v2", {}),
    "v3 (the crouch-tolerant variant)": ("rewdecomp/AidaWalk-v3", {}),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/results/aida", help="folder for the two files")
    parser.add_argument(
        "--noise", action="store_true", help="the exploration-noise tolerance table instead"
    )
    parser.add_argument("--seeds", type=int, default=20, help="episodes per --noise setting")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.noise:
        write_tolerance(noise_tolerance(seeds=range(args.seeds)), out)
        print((out / "noise_tolerance.md").read_text())
        return 0
    write_analysis(VARIANTS, out / "reward_analysis.json", out / "reward_analysis.md")
    print((out / "reward_analysis.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
