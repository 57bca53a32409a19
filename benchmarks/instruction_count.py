"""Machine instructions per env step of one learner's training loop on Hopper-v5, before and
after a change: a count, not a time, so other jobs on the cores do not move it.

Each tree's loop runs twice under ``valgrind --tool=callgrind`` (in fresh processes importing
rewdecomp from that tree): once to ``--start`` + 50 steps, once ``--steps`` further; the
difference of the two totals, divided by ``--steps``, is the instructions per env step of the
loop after its warm-up (env steps, replay, gradient updates, the interpreter around them),
without the imports and set-up both runs share. Needs valgrind.

    git clone -q . /tmp/before && git -C /tmp/before checkout -q HEAD~1
    python benchmarks/instruction_count.py --before /tmp/before --algos hdpg hdsac
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def tree_env(tree: Path, extensions: Path) -> dict[str, str]:
    """The environment of a process importing rewdecomp from ``tree``, its native extensions
    built (before counting) into a folder of its own."""
    env = {**os.environ, "PYTHONPATH": str(tree), "REWDECOMP_QUIET": "1", "PYTHONHASHSEED": "0"}
    env["TORCH_EXTENSIONS_DIR"] = str(extensions)
    build = "from rewdecomp.algos import native; native.load()"
    subprocess.run([sys.executable, "-c", build], env=env, cwd=tree, check=True)
    return env


def total_instructions(env: dict[str, str], algo: str, start: int, steps: int, seed: int) -> int:
    """Instructions callgrind counts for a process (environment ``env``) that trains ``algo``
    for ``start`` + 50 + ``steps`` env steps."""
    code = (
        "import torch; torch.set_num_threads(1); "
        "from rewdecomp.training.registry import algorithm_class; "
        f"cls = algorithm_class({algo!r}); "
        f"cfg = cls.Config(start_steps={start}, batch_size=64, eval_every=10**9, "
        "log_every=10**9, checkpoint_every=10**9); "
        f"cls('Hopper-v5', cfg, seed={seed}).learn({start + 50 + steps}, progress=False, "
        "finalize=False)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        run = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c",
             code],
            env=env, cwd=tmp, capture_output=True, text=True,
        )  # fmt: skip
        if run.returncode != 0:
            raise SystemExit(f"the count for {env['PYTHONPATH']} failed:\n{run.stderr[-2000:]}")
        found = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.MULTILINE)
        if found is None:
            raise SystemExit(f"no instruction total in callgrind's output: {out}")
        return int(found.group(1))


def per_step(env: dict[str, str], algo: str, start: int, steps: int, seed: int) -> float:
    """Instructions per env step of ``algo``'s loop after ``start`` + 50 warm-up steps."""
    base = total_instructions(env, algo, start, 0, seed)
    return (total_instructions(env, algo, start, steps, seed) - base) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", required=True, help="the source tree before the change")
    parser.add_argument("--after", default=str(HERE.parent), help="after it (default: this one)")
    parser.add_argument("--algos", nargs="+", default=["hdpg"])
    parser.add_argument("--start", type=int, default=100, help="random steps before updates")
    parser.add_argument("--steps", type=int, default=300, help="counted steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        parser.error("valgrind is not installed (Debian: apt-get install valgrind)")
    trees = {"before": Path(args.before).resolve(), "after": Path(args.after).resolve()}
    for name, tree in trees.items():
        if not (tree / "rewdecomp" / "__init__.py").exists():
            parser.error(f"--{name} {tree} holds no rewdecomp package")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        envs = {n: tree_env(t, Path(tmp) / n) for n, t in trees.items()}
        for algo in args.algos:
            counts = {
                n: per_step(env, algo, args.start, args.steps, args.seed) for n, env in envs.items()
            }
            ratio = counts["after"] / counts["before"]
            rows.append({"algo": algo, **counts, "after_over_before": ratio})
            print(
                f"{algo}: {counts['before']:,.0f} instructions per env step before, "
                f"{counts['after']:,.0f} after: after / before {ratio:.4f}",
                flush=True,
            )
    if args.json:
        record = {
            "what": "instructions per env step (callgrind), Hopper-v5",
            "start": args.start,
            "steps": args.steps,
            "seed": args.seed,
            "rows": rows,
        }
        partial = Path(f"{args.json}.tmp")
        partial.write_text(json.dumps(record, indent=2) + "\n")
        partial.replace(args.json)


if __name__ == "__main__":
    main()
