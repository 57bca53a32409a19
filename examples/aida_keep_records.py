"""Copy an AIDA training run's small records into a results folder, for committing.

    python examples/aida_keep_records.py runs/v2-hdpg-s0 docs/results/aida/training/v2_hdpg_s0

Copies what ``examples/train_aida.py`` and ``examples/select_policy.py`` wrote that is small and
needs no checkpoint to read: ``config.json``, ``metrics.json``, ``walk.json``, ``curves.json``,
``rise.json``, ``critic.json``, ``weights.json``, ``components.png``, ``demos.json`` (a run started
from the ZMP walker), ``selection.json`` and the
selected policy, ``selected.pt`` (the actor and its observation statistics, about 2 MB, so that
the benchmark can run it from the records; :func:`check_selected` checks it is the policy the
selection names). A
``weights.json`` the run lacks is written from its TensorBoard event files
(``rewdecomp.training.curves.weight_summary``: the m_k trajectory and its band). The checkpoints
and the other kept policies stay in the run folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from rewdecomp.studies.aida.selection import file_digest
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic
from rewdecomp.training.curves import read_scalars, weight_summary

RECORDS = (
    "config.json",
    "metrics.json",
    "walk.json",
    "curves.json",
    "rise.json",
    "critic.json",
    "weights.json",
    "components.png",
    "demos.json",
    "selection.json",
    "selected.pt",
)


def check_selected(run: Path) -> None:
    """Raise ValueError when ``run/selected.pt`` is not the policy ``selection.json`` chose
    (its SHA-256 differs: a later selection or a copy by hand); nothing to check without both."""
    policy, selection = run / "selected.pt", run / "selection.json"
    if not (policy.exists() and selection.exists()):
        return
    wanted = json.loads(selection.read_text())["selected"].get("sha256")
    found = file_digest(policy)
    if wanted is not None and found != wanted:
        raise ValueError(
            f"{policy} (sha256 {found[:12]}...) is not the policy {selection} selected "
            f"({wanted[:12]}...): run examples/select_policy.py {run} again"
        )


def keep_records(run: Path, dest: Path) -> list[str]:
    """Copy :data:`RECORDS` of ``run`` that exist to ``dest`` (atomically); returns their
    names. Raises FileNotFoundError when ``run`` has no config.json (not a run folder) and
    ValueError when its ``selected.pt`` is not the selection's (:func:`check_selected`)."""
    if not (run / "config.json").exists():
        raise FileNotFoundError(f"{run} holds no config.json: not a run folder")
    check_selected(run)
    dest.mkdir(parents=True, exist_ok=True)
    kept = []
    for name in RECORDS:
        if (run / name).exists():
            with atomic_file(dest / name) as tmp:
                shutil.copyfile(run / name, tmp)
            kept.append(name)
    if "weights.json" not in kept:
        names = json.loads((run / "config.json").read_text())["components"]
        tags = [f"weights/{n}" for n in names]
        data = read_scalars(run, tags)
        if all(len(data[t]) for t in tags):
            write_text_atomic(dest / "weights.json", json.dumps(weight_summary(data, names)))
            kept.append("weights.json")
    return kept


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the run folder (train_aida.py --out)")
    parser.add_argument("dest", type=Path, help="the results folder to copy the records to")
    args = parser.parse_args(argv)
    try:
        kept = keep_records(args.run, args.dest)
    except (FileNotFoundError, ValueError) as exc:
        print(f"aida_keep_records.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.dest}: {', '.join(kept)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
