"""The deployment table: every committed AIDA policy exported and run from its bundle alone,
through a real loop's sensor noise and 0 / 1 / 2 control periods of latency, on flat ground
and 10 N pushes; and its inference time, torch against onnxruntime.

    python examples/deploy_table.py --trials 20 --workers 1 --out docs/results/deploy

Writes OUT/trials.csv (one row per trial), OUT/latency.json and OUT/table.md (generated from
both by rewdecomp.studies.aida.deploy_report.deploy_markdown). Policies already in trials.csv are
kept (rerun to go on after an interruption).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rewdecomp.bundle import BundleController, PolicyBundle, latency_summary
from rewdecomp.export import export_policy
from rewdecomp.studies.aida.challenges import (
    TRIAL_ENV,
    Trial,
    read_trials_csv,
    run_trial,
    trials_csv,
)
from rewdecomp.studies.aida.deploy_report import SETTINGS, deploy_markdown, deploy_trials
from rewdecomp.training.checkpoint import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]
POLICIES = sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "examples/checkpoints").glob("aida_*.pt")
)
KEEP = (
    *("distance", "fell", "success", "yaw_max_deg", "lateral_max_m", "airborne"),
    *("speed_before", "speed_after"),
)

_bundles: dict[str, PolicyBundle] = {}


def _one_thread() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"


def _trial(job: tuple[str, str, dict, Trial]) -> dict:
    bundle_dir, setting, faults, trial = job
    if bundle_dir not in _bundles:
        _bundles[bundle_dir] = PolicyBundle(bundle_dir)
    controller = BundleController(_bundles[bundle_dir], faults, env_overrides=TRIAL_ENV)
    record = run_trial(trial, controller)
    keep = {k: record[k] for k in KEEP if k in record}
    return {
        "setting": setting,
        "challenge": trial.challenge,
        "direction": trial.direction,
        "value": trial.value,
        "seed": trial.seed,
        **keep,
    }


def robot_of(bundle: PolicyBundle) -> str:
    length, width = bundle.manifest["env"]["env_kwargs"].get("sole_scale", (1.5, 1.0))
    return f"{12 * length:g} x {7 * width:g} cm"


def inference_times(checkpoint: str, bundle: PolicyBundle, n: int = 1000) -> dict:
    """Per-step inference time on ``n`` observations recorded in noiseless flat trials: the
    torch policy's ``predict`` and the bundle's onnxruntime session, one thread each."""
    import torch

    from rewdecomp.training.agent import Agent

    torch.set_num_threads(1)
    seen: list[np.ndarray] = []

    class Recorder(BundleController):
        def act(self, obs, env):
            seen.append(np.asarray(obs, dtype=np.float64))
            return super().act(obs, env)

    seed = 9000
    while len(seen) < n:
        run_trial(
            Trial(checkpoint, "flat", 0.0, "", seed), Recorder(bundle, env_overrides=TRIAL_ENV)
        )
        seed += 1
    agent = Agent.load(ROOT / checkpoint)
    for obs in seen[:50]:  # warm-up: first calls allocate
        agent.predict(obs)
        bundle(obs)
    times: dict[str, list[float]] = {"torch": [], "onnx": []}
    for obs in seen[:n]:
        for name, fn in (("torch", agent.predict), ("onnx", bundle)):
            start = time.perf_counter()
            fn(obs)
            times[name].append(time.perf_counter() - start)
    return {name: latency_summary(t) for name, t in times.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policies", nargs="+", default=POLICIES)
    parser.add_argument("--trials", type=int, default=20, help="trials per cell")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default="docs/results/deploy")
    parser.add_argument(
        "--retime",
        action="store_true",
        help="measure the inference times again (on a quiet machine), keeping the trials",
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    records = read_trials_csv(out / "trials.csv") if (out / "trials.csv").exists() else []
    latency_path = out / "latency.json"
    latency = json.loads(latency_path.read_text()) if latency_path.exists() else {}
    done = {r["policy"] for r in records}
    with tempfile.TemporaryDirectory() as tmp:
        for checkpoint in args.policies:
            name = Path(checkpoint).stem
            bundle_dir = str(Path(tmp) / name)
            if name in done and name in latency and not args.retime:
                print(f"{name}: kept from {out / 'trials.csv'}")
                continue
            export_policy(ROOT / checkpoint, bundle_dir, "onnx")
            bundle = PolicyBundle(bundle_dir)
            if name in done and args.retime:
                latency[name] = inference_times(checkpoint, bundle)
                write_text_atomic(latency_path, json.dumps(latency, indent=2))
                print(f"{name}: timed again")
                continue
            robot = robot_of(bundle)
            jobs = [
                (bundle_dir, setting, faults, t)
                for setting, faults in SETTINGS.items()
                for t in deploy_trials(checkpoint, args.trials)
            ]
            started = time.time()
            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(args.workers, ctx, initializer=_one_thread) as pool:
                new = list(pool.map(_trial, jobs, chunksize=4))
            records = [r for r in records if r["policy"] != name]
            records += [{"policy": name, "robot": robot, **r} for r in new]
            records.sort(key=lambda r: r["policy"])  # stable: a policy's rows keep their order
            latency[name] = inference_times(checkpoint, bundle)
            write_text_atomic(out / "trials.csv", trials_csv(records))
            write_text_atomic(latency_path, json.dumps(latency, indent=2))
            wins = sum(bool(r["success"]) for r in new)
            print(f"{name}: {len(new)} trials, {wins} successes, {time.time() - started:.0f} s")
    write_text_atomic(out / "table.md", deploy_markdown(records, latency))
    print(f"table: {out / 'table.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
