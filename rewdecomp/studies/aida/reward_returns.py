"""What the comparison's reward pays the selected policies, beside the straight walk it asks for.

A learner that ends far from walking straight may have found the optimum of a reward that pays
something else, or failed to find the optimum of one that pays straight walking. This tells the
two apart: it runs the benchmark's flat-ground trials (the harness's env, seeds from 0) for the
stand pose, the closed-loop ZMP walker and each v2 run's selected policy, and sums the reward
the learners trained on (``rewdecomp/AidaWalk-v2``, raw, the weighted components) over each 10 s
trial, undiscounted and discounted by gamma from the first step.

    python -m rewdecomp.studies.aida.reward_returns   # docs/results/aida/v2_reward_returns.json

Runs already in the file with the same policy (sha256) are kept, so landing a seed reruns only
that seed. The v2 report (training_report) tabulates the file.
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

from rewdecomp.envs.aida import COMPONENTS
from rewdecomp.studies.aida.challenges import ENV_ID, Controller, Trial, run_trial
from rewdecomp.studies.aida.seed_challenges import v2_runs
from rewdecomp.studies.aida.stats import mean_sd
from rewdecomp.training.checkpoint import write_text_atomic

RESULTS = Path("docs/results/aida")
RETURNS_FILE = "v2_reward_returns.json"
#: Flat-ground trials per controller (benchmark seeds 0 .. TRIALS - 1).
TRIALS = 20
GAMMA = 0.99
#: The harness's reference controllers (rewdecomp.control.zmp.WALKERS, the stand pose), beside
#: the runs' selected policies.
REFERENCES = ("stand", "zmp", "zmp-tall", "zmp-open")


def trial_return(controller: Controller, seed: int, gamma: float = GAMMA) -> dict[str, Any]:
    """One flat-ground trial of ``controller`` (the harness's, :func:`run_trial`): its return
    G = sum_t r_t and discounted return sum_t gamma^t r_t (r_t: the env's raw reward, the sum
    of the weighted components), each component's return, whether it fell and the distance
    walked (m)."""
    infos: list[dict[str, Any]] = []
    record = run_trial(Trial(controller.spec, "flat", 0.0, "", seed), controller, infos.append)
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


def controller_returns(spec: str, trials: int = TRIALS) -> list[dict[str, Any]]:
    """:func:`trial_return` of ``spec`` (a harness controller name or a policy's path) on the
    flat-ground trials of seeds 0 .. ``trials`` - 1."""
    controller = Controller(spec)
    return [trial_return(controller, seed) for seed in range(trials)]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def update_returns(
    runs: Sequence[Path], path: str | os.PathLike[str], trials: int = TRIALS
) -> dict[str, Any]:
    """Bring the file at ``path`` up to date with the references and every run of ``runs``
    that has a ``selected.pt``: entries whose policy (sha256) and trial count are unchanged
    are kept, the others rerun. Writes atomically and returns the contents."""
    path = Path(path)
    try:
        old = json.loads(path.read_text()).get("entries", {}) if path.exists() else {}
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
    head = {"gamma": GAMMA, "env": ENV_ID}
    for name, spec, sha in todo:
        kept = old.get(name)
        if kept and kept["sha256"] == sha and len(kept["trials"]) == trials:
            entries[name] = kept
        else:
            entries[name] = {"sha256": sha, "trials": controller_returns(spec, trials)}
            # each entry kept as it lands, beside the old ones still to be visited
            partial = {**head, "entries": {**old, **entries}}
            write_text_atomic(path, json.dumps(partial, indent=1))
    out = {**head, "entries": entries}
    write_text_atomic(path, json.dumps(out, indent=1))
    return out


def returns_lines(
    path: str | os.PathLike[str], algos: dict[str, str], order: Sequence[str]
) -> list[str]:
    """The v2 report's table of the file at ``path``: the references' mean return over their
    trials and, per learner of ``order`` (``algos``: run name -> learner), the mean ± sd over
    seeds of each seed's mean return, undiscounted and discounted, and of its share of falls.
    Empty before the file exists."""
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
    lines = [
        "",
        f"What the learners' reward (`{data['env']}`, raw) pays over each of the benchmark's "
        f"first {', '.join(map(str, trials))} flat-ground trials (10 s): the return, the return "
        f"discounted by γ = {data['gamma']} from the first step, and the share of trials that "
        "end in a fall; per learner the mean ± sd over seeds of each selected policy's mean "
        "(`python -m rewdecomp.studies.aida.reward_returns`):",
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
    args = parser.parse_args(argv)
    results = Path(args.results)
    update_returns(v2_runs(results), results / RETURNS_FILE, args.trials)
    print(f"wrote {results / RETURNS_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
