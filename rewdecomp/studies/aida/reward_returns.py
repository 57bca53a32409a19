"""What a reward variant pays the selected policies, beside the straight walk it asks for.

A learner that ends far from walking straight may have found the optimum of a reward that pays
something else, or failed to find the optimum of one that pays straight walking. This tells the
two apart: it runs the benchmark's flat-ground trials (the harness's env, seeds from 0) for the
stand pose, the closed-loop ZMP walkers and the selected policy of each of the comparison's runs
(on v2 and on v3), and sums a variant's reward (raw, the weighted components; by default
``rewdecomp/AidaWalk-v2``) over each 10 s trial, undiscounted and discounted by gamma from the
first step. Another variant's reward is read on the same robot and physics: the trial env takes that
variant's reward settings only (:func:`reward_settings`).

    python -m rewdecomp.studies.aida.reward_returns   # docs/results/aida/v2_reward_returns.json
    python -m rewdecomp.studies.aida.reward_returns --reward rewdecomp/AidaWalk-v3   # v3_...

Runs already in the file with the same policy (sha256) are kept, so landing a seed reruns only
that seed. The comparison's reports (training_report) tabulate the files.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp import AIDA_VARIANTS
from rewdecomp.envs.aida import COMPONENTS, AidaWalkEnv
from rewdecomp.studies.aida.challenges import ENV_ID, Controller, Trial, run_trial
from rewdecomp.studies.aida.seed_challenges import REWARDS, comparison_runs
from rewdecomp.studies.aida.stats import mean_sd
from rewdecomp.training.checkpoint import write_text_atomic

RESULTS = Path("docs/results/aida")
RETURNS_FILE = "v2_reward_returns.json"
#: The variant whose reward the v2 report also reads the same trials with.
V3_ENV = "rewdecomp/AidaWalk-v3"
#: The env settings that make a variant's reward; the others are its robot and physics.
REWARD_KEYS = ("variant", "step_reward", "straight_terms", "height_free", "flight_cost")
#: Flat-ground trials per controller (benchmark seeds 0 .. TRIALS - 1).
TRIALS = 20
GAMMA = 0.99
#: The harness's reference controllers (rewdecomp.control.zmp.WALKERS, the stand pose), beside
#: the runs' selected policies.
REFERENCES = ("stand", "zmp", "zmp-tall", "zmp-open")


def returns_file(reward_env: str = ENV_ID) -> str:
    """The file name of ``reward_env``'s returns: ``"v2_reward_returns.json"`` for v2."""
    return f"{reward_env.rsplit('-', 1)[-1]}_reward_returns.json"


def reward_settings(reward_env: str) -> dict[str, Any]:
    """The registered AIDA id ``reward_env``'s reward settings (:data:`REWARD_KEYS`, the
    env's defaults where the id sets none), to read that reward on any AIDA robot."""
    import inspect

    if reward_env not in AIDA_VARIANTS:
        raise ValueError(
            f"unknown AIDA reward {reward_env!r}; expected one of {list(AIDA_VARIANTS)}"
        )
    defaults = inspect.signature(AidaWalkEnv).parameters
    kwargs = AIDA_VARIANTS[reward_env]
    return {k: kwargs.get(k, defaults[k].default) for k in REWARD_KEYS}


def trial_return(
    controller: Controller, seed: int, gamma: float = GAMMA, reward_env: str = ENV_ID
) -> dict[str, Any]:
    """One flat-ground trial of ``controller`` (the harness's, :func:`run_trial`): its return
    G = sum_t r_t and discounted return sum_t gamma^t r_t (r_t: ``reward_env``'s raw reward,
    the sum of the weighted components), each component's return, whether it fell and the
    distance walked (m)."""
    infos: list[dict[str, Any]] = []
    trial = Trial(controller.spec, "flat", 0.0, "", seed)
    record = run_trial(trial, controller, infos.append, reward_settings(reward_env))
    v = np.array([[info[f"reward_{n}"] for n in COMPONENTS] for info in infos], np.float64)
    total = v.sum(axis=1)
    return {
        "seed": seed,
        "return": float(total.sum()),
        "discounted": float((gamma ** np.arange(len(total)) * total).sum()),
        "components": dict(zip(COMPONENTS, v.sum(axis=0).tolist())),
        "fell": bool(record["fell"]),
        "distance": float(record["distance"]),
    }


def controller_returns(
    spec: str, trials: int = TRIALS, reward_env: str = ENV_ID
) -> list[dict[str, Any]]:
    """:func:`trial_return` of ``spec`` (a harness controller name or a policy's path) on the
    flat-ground trials of seeds 0 .. ``trials`` - 1."""
    controller = Controller(spec)
    return [trial_return(controller, seed, reward_env=reward_env) for seed in range(trials)]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def update_returns(
    runs: Sequence[Path],
    path: str | os.PathLike[str],
    trials: int = TRIALS,
    reward_env: str = ENV_ID,
) -> dict[str, Any]:
    """Bring the file at ``path`` (``reward_env``'s returns) up to date with the references
    and every run of ``runs`` that has a ``selected.pt``: entries whose policy (sha256) and
    trial count are unchanged are kept, the others rerun. Writes atomically and returns the
    contents."""
    path = Path(path)
    try:
        stored = json.loads(path.read_text()) if path.exists() else {}
        old = stored.get("entries", {}) if stored.get("env", reward_env) == reward_env else {}
    except (json.JSONDecodeError, AttributeError) as err:
        raise ValueError(
            f"{path} is not a returns file (JSON with an 'entries' object): {err}; move it "
            "aside to rebuild it"
        ) from err
    entries: dict[str, Any] = {}
    todo: list[tuple[str, str, str | None]] = [(name, name, None) for name in REFERENCES]
    for run in runs:
        policy = Path(run) / "selected.pt"
        if policy.exists():
            todo.append((Path(run).name, str(policy), _sha256(policy)))
    head = {"gamma": GAMMA, "env": reward_env}
    for name, spec, sha in todo:
        kept = old.get(name)
        if kept and kept["sha256"] == sha and len(kept["trials"]) == trials:
            entries[name] = kept
        else:
            entries[name] = {
                "sha256": sha,
                "trials": controller_returns(spec, trials, reward_env),
            }
            # each entry kept as it lands, beside the old ones still to be visited
            partial = {**head, "entries": {**old, **entries}}
            write_text_atomic(path, json.dumps(partial, indent=1))
    out = {**head, "entries": entries}
    write_text_atomic(path, json.dumps(out, indent=1))
    return out


def returns_lines(
    path: str | os.PathLike[str],
    algos: dict[str, str],
    order: Sequence[str],
    learners_env: str = ENV_ID,
) -> list[str]:
    """A comparison report's table of the file at ``path`` (``learners_env``: the variant its
    runs trained on, whose reward the table calls the learners'): the references' mean return
    over their trials and, per learner of ``order`` (``algos``: run name -> learner), the mean
    ± sd over seeds of each seed's mean return, undiscounted and discounted, and of its share
    of falls. Empty before the file exists."""
    path = Path(path)
    if not path.exists():
        return []
    data = json.loads(path.read_text())
    entries = data["entries"]

    def means(name: str) -> tuple[float, float, float]:
        t = entries[name]["trials"]
        return (
            float(np.mean([r["return"] for r in t])),
            float(np.mean([r["discounted"] for r in t])),
            float(np.mean([r["fell"] for r in t])),
        )

    trials = sorted({len(e["trials"]) for e in entries.values()})
    env = data["env"]
    whose = "the learners' reward" if env == learners_env else "the reward"
    option = "" if env == ENV_ID else f" --reward {env}"
    lines = [
        "",
        f"What {whose} (`{env}`, raw) pays over each of the benchmark's first "
        f"{', '.join(map(str, trials))} flat-ground trials (10 s): the return, the return "
        f"discounted by γ = {data['gamma']} from the first step, and the share of trials that "
        "end in a fall; per learner the mean ± sd over seeds of each selected policy's mean "
        f"(`python -m rewdecomp.studies.aida.reward_returns{option}`):",
        "",
        "| controller | seeds | return | discounted return | falls |",
        "|---|---|---|---|---|",
    ]
    for name in REFERENCES:
        if name in entries:
            g, d, f = means(name)
            lines.append(f"| {name} | - | {g:.1f} | {d:.1f} | {f:.2f} |")
    by_algo: dict[str, list[tuple[float, float, float]]] = {}
    for run, algo in algos.items():
        if run in entries:
            by_algo.setdefault(algo, []).append(means(run))
    for algo in [a for a in order if a in by_algo]:
        seeds = by_algo[algo]
        cells = [mean_sd([s[i] for s in seeds], digits) for i, digits in ((0, 1), (1, 1), (2, 2))]
        lines.append(f"| {algo} | {len(seeds)} | {' | '.join(cells)} |")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(RESULTS), help="docs/results/aida or a copy")
    parser.add_argument("--trials", type=int, default=TRIALS, help="flat trials per controller")
    parser.add_argument(
        "--reward", default=ENV_ID, choices=list(AIDA_VARIANTS), help="whose reward to sum"
    )
    args = parser.parse_args(argv)
    results = Path(args.results)
    path = results / returns_file(args.reward)
    runs = [run for reward in REWARDS for run in comparison_runs(results, reward)]
    update_returns(runs, path, args.trials, args.reward)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
