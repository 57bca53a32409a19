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

``--selection push`` keeps the push selection's ``selection_push.json`` and ``selected_push.pt``
(``select_policy.py --criterion push``) under those two names instead.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from rewdecomp.studies.aida.push_selection import PUSH_SELECTED_NAME, PUSH_SELECTION_NAME
from rewdecomp.studies.aida.selection import SELECTED_NAME, SELECTION_NAME, file_digest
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


#: Per selection, the run's files kept as ``selection.json`` and ``selected.pt``.
SELECTIONS = {
    "flat": (SELECTION_NAME, SELECTED_NAME),
    "push": (PUSH_SELECTION_NAME, PUSH_SELECTED_NAME),
}


def check_selected(run: Path, selection_name: str = "flat") -> None:
    """Raise ValueError when the run's selected policy (``selected.pt`` for ``"flat"``) is not
    the policy its selection table chose (its SHA-256 differs: a later selection or a copy by
    hand); nothing to check without both."""
    table, chosen = SELECTIONS[selection_name]
    policy, selection = run / chosen, run / table
    if not (policy.exists() and selection.exists()):
        return
    wanted = json.loads(selection.read_text())["selected"].get("sha256")
    found = file_digest(policy)
    if wanted is not None and found != wanted:
        raise ValueError(
            f"{policy} (sha256 {found[:12]}...) is not the policy {selection} selected "
            f"({wanted[:12]}...): run examples/select_policy.py {run} again"
        )


def keep_records(run: Path, dest: Path, selection: str = "flat") -> list[str]:
    """Copy :data:`RECORDS` of ``run`` that exist to ``dest`` (atomically), the ``selection``'s
    table and policy (:data:`SELECTIONS`) as ``selection.json`` and ``selected.pt``; returns
    their names. Raises FileNotFoundError when ``run`` has no config.json (not a run folder)
    or lacks the push selection it is asked for, and ValueError when its selected policy is
    not the selection's (:func:`check_selected`)."""
    if not (run / "config.json").exists():
        raise FileNotFoundError(f"{run} holds no config.json: not a run folder")
    if selection not in SELECTIONS:
        raise ValueError(f"selection must be one of {tuple(SELECTIONS)}, got {selection!r}")
    source = dict(zip(SELECTIONS["flat"], SELECTIONS[selection], strict=True))
    if selection != "flat" and not (run / source["selection.json"]).exists():
        raise FileNotFoundError(
            f"{run} holds no {source['selection.json']}: run examples/select_policy.py {run} "
            f"--criterion {selection} first"
        )
    check_selected(run, selection)
    dest.mkdir(parents=True, exist_ok=True)
    kept = []
    for name in RECORDS:
        path = run / source.get(name, name)
        if path.exists():
            with atomic_file(dest / name) as tmp:
                shutil.copyfile(path, tmp)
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
    parser.add_argument(
        "--selection",
        default="flat",
        choices=tuple(SELECTIONS),
        help="which selection's table and policy to keep (push: select_policy.py --criterion push)",
    )
    args = parser.parse_args(argv)
    try:
        kept = keep_records(args.run, args.dest, args.selection)
    except (FileNotFoundError, ValueError) as exc:
        print(f"aida_keep_records.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.dest}: {', '.join(kept)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
