"""Copy an AIDA training run's small records into a results folder, for committing.

    python examples/aida_keep_records.py runs/v2-hdpg-s0 docs/results/aida/training/v2_hdpg_s0

Copies what ``examples/train_aida.py`` and ``examples/select_policy.py`` wrote that is small and
needs no checkpoint to read: ``config.json``, ``metrics.json``, ``walk.json``, ``curves.json``,
``rise.json``, ``critic.json``, ``weights.json``, ``components.png`` and ``selection.json``. A
``weights.json`` the run lacks is written from its TensorBoard event files
(``rewdecomp.training.curves.weight_summary``: the m_k trajectory and its band). The checkpoints
and kept policies stay in the run folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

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
    "selection.json",
)


def keep_records(run: Path, dest: Path) -> list[str]:
    """Copy :data:`RECORDS` of ``run`` that exist to ``dest`` (atomically); returns their
    names. Raises FileNotFoundError when ``run`` has no config.json (not a run folder)."""
    if not (run / "config.json").exists():
        raise FileNotFoundError(f"{run} holds no config.json: not a run folder")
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
    except FileNotFoundError as exc:
        print(f"aida_keep_records.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.dest}: {', '.join(kept)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
