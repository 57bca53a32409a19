"""The ``rewdecomp`` command line: demo, envs, train, eval."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import threading
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

from rewdecomp.errors import (
    RewdecompError,
    RewdecompWarning,
    TrainingStoppedError,
    WriteError,
    report_stop,
)
from rewdecomp.training.registry import algorithm_names

#: Exit status after a closed pipe (``rewdecomp envs | head``): 128 + SIGPIPE, as shell tools.
BROKEN_PIPE = 141


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _demo(args: argparse.Namespace) -> int:
    from rewdecomp.demo import run_demo

    run_demo(
        env_id=args.env,
        episodes=args.episodes,
        num_envs=args.num_envs,
        period=args.period,
        seed=args.seed,
        sigma=args.sigma,
    )
    return 0


def _envs(args: argparse.Namespace) -> int:
    import rewdecomp

    for env_id in rewdecomp.bundled_env_ids():
        with warnings.catch_warnings():  # the v4 ids are listed on purpose (docs/decompositions.md)
            warnings.filterwarnings(
                "ignore", message=".*is out of date", category=DeprecationWarning
            )
            env = rewdecomp.make(env_id)
        print(f"{env_id}\n{env.decomposition.describe()}\n", flush=True)
        env.close()
    return 0


def _user_imports_from_cwd() -> None:
    """Let ``--env mypkg.envs:EnvId`` and ``--decomposition`` import from the current folder,
    as ``python -m`` would (the installed command's path does not hold it)."""
    if "" not in sys.path and os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())


def _env_recipe(args: argparse.Namespace):
    from rewdecomp.envs.recipe import EnvRecipe

    return EnvRecipe(id=args.env, decomposition=args.decomposition)


def build_config(args: argparse.Namespace):
    """The config of ``train``: preset, then the file, then ``--set`` overrides."""
    from rewdecomp.training.registry import algorithm_class

    cls = algorithm_class(args.algo)
    config = cls.Config.preset(args.preset)
    if args.config:
        config = config.with_file(args.config)
    return config.with_overrides(args.set or [])


@contextlib.contextmanager
def claimed(logdir: Path) -> Iterator[None]:
    """Hold ``logdir`` for this process (RunFolderInUseError if a live one holds it)."""
    from rewdecomp.training.run_lock import claim, release

    claim(logdir)
    try:
        yield
    finally:
        release(logdir)


def _train(args: argparse.Namespace) -> int:
    from rewdecomp.training.registry import algorithm_class

    _user_imports_from_cwd()
    if args.continue_from:
        return _continue(args)
    missing = [f"--{name}" for name in ("algo", "env") if getattr(args, name) is None]
    if missing:
        print(f"rewdecomp train: error: {' and '.join(missing)} required", file=sys.stderr)
        return 2
    cls = algorithm_class(args.algo)
    config = build_config(args)
    recipe = _env_recipe(args)
    logdir = Path(args.logdir or f"runs/{args.algo}-{args.env.replace(':', '.')}-s{args.seed}")
    with claimed(logdir):
        return _train_in(args, cls, config, recipe, logdir)


def _train_in(args: argparse.Namespace, cls, config, recipe, logdir: Path) -> int:
    from rewdecomp.training.agent import CHECKPOINT_NAME, resume_mismatch
    from rewdecomp.training.loading import adopt_free_settings

    ckpt = logdir / CHECKPOINT_NAME
    if ckpt.exists() and not args.resume:
        print(
            f"rewdecomp: error: {logdir} already holds a run ({ckpt}); pass --resume to continue "
            "it, or choose another --logdir",
            file=sys.stderr,
        )
        return 2
    if args.resume and ckpt.exists():
        agent = cls.load(ckpt, logdir=logdir, device=args.device, threads=args.threads)
        mismatch = resume_mismatch(agent, config, recipe, args.seed)
        if mismatch:
            print(f"rewdecomp: error: --resume with other {mismatch}", file=sys.stderr)
            return 2
        adopt_free_settings(agent, config)
        if args.steps <= agent.num_steps:
            return _nothing_to_train(logdir, agent.num_steps, args.steps)
        print(f"resuming {logdir} at step {agent.num_steps:,}", file=sys.stderr)
    else:
        agent = cls(recipe, config, seed=args.seed, logdir=logdir, device=args.device,
                    threads=args.threads)  # fmt: skip
    agent.learn(args.steps, progress=not args.no_progress)
    print(_summary(agent, logdir))
    return 0


def _continue(args: argparse.Namespace) -> int:
    """``train --continue-from``: rewdecomp.algos.off_policy.continued_run in --logdir."""

    given = [f"--{n}" for n in ("algo", "env", "decomposition", "config") if getattr(args, n)]
    if given:
        print(
            f"rewdecomp train: error: --continue-from takes the checkpoint's settings; drop "
            f"{', '.join(given)} (--set changes what may change)",
            file=sys.stderr,
        )
        return 2
    if args.logdir is None:
        print("rewdecomp train: error: --continue-from needs --logdir", file=sys.stderr)
        return 2
    logdir = Path(args.logdir)
    with claimed(logdir):
        return _continue_in(args, logdir)


def _continue_in(args: argparse.Namespace, logdir: Path) -> int:
    from rewdecomp.algos.off_policy import continued_run
    from rewdecomp.training.agent import CHECKPOINT_NAME
    from rewdecomp.training.config import parse_items

    if (logdir / CHECKPOINT_NAME).exists() and not args.resume:
        print(
            f"rewdecomp: error: {logdir} already holds a run; pass --resume to continue it, or "
            "choose another --logdir",
            file=sys.stderr,
        )
        return 2
    agent, resumed = continued_run(
        args.continue_from, logdir, parse_items(args.set or []), device=args.device,
        threads=args.threads,
    )  # fmt: skip
    if resumed and args.steps <= agent.num_steps:
        return _nothing_to_train(logdir, agent.num_steps, args.steps)
    verb = "resuming" if resumed else "continuing"
    print(f"{verb} {args.continue_from} in {logdir} at step {agent.num_steps:,}", file=sys.stderr)
    agent.learn(args.steps, progress=not args.no_progress)
    print(_summary(agent, logdir))
    return 0


def _nothing_to_train(logdir: Path, done: int, asked: int) -> int:
    """``--resume --steps N`` with N no more than the run has: nothing is written."""
    if asked == done:
        print(f"{logdir} already has {done:,} steps: nothing to train")
        return 0
    print(
        f"rewdecomp: error: {logdir} already has {done:,} steps and --steps counts all of them: "
        f"ask for more than {done:,}, not {asked:,} (the checkpoints are left as they are)",
        file=sys.stderr,
    )
    return 2


def _summary(agent, logdir: Path) -> str:
    m = agent.metrics()
    text = (
        f"{agent.algo} {agent.env_id} seed {agent.seed}: {agent.num_steps:,} steps, "
        f"{agent.num_updates:,} updates, best average test return {_num(m['best_return'])}, "
        f"final {_num(m['final_return'])} ({logdir})"
    )
    if agent.num_updates == 0:
        text += "; no gradient update was made, so the policy is the untrained one"
    return text


def _num(value: float | None) -> str:
    return "n/a (no evaluation)" if value is None else f"{value:.1f}"


def _eval(args: argparse.Namespace) -> int:
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    from rewdecomp.training.agent import Agent
    from rewdecomp.training.video import write_video

    _user_imports_from_cwd()
    env = _env_recipe(args) if args.env else None
    agent = Agent.load(args.checkpoint, env=env, device=args.device, threads=args.threads)
    seed = args.seed if args.seed is not None else agent.seed + 2_000_000
    result = agent.evaluate(episodes=args.episodes, seed=seed)
    names = agent.component_names
    report = {
        "checkpoint": str(args.checkpoint),
        "algo": agent.algo,
        "env": agent.env_id,
        "steps_trained": agent.num_steps,
        "episodes": args.episodes,
        "return_mean": result.mean,
        "return_std": result.std,
        "length_mean": float(result.lengths.mean()),
        "components": dict(zip(names, result.component_means().tolist())),
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"{agent.algo} on {agent.env_id} ({agent.num_steps:,} training steps), "
            f"{args.episodes} deterministic episodes:"
        )
        print(
            f"  return      {result.mean:10.2f} +- {result.std:.2f}"
            f"   (length {report['length_mean']:.0f})"
        )
        for name, value in report["components"].items():
            print(f"  {name:<11} {value:10.2f}")
    if args.video:
        env = agent.build_env(render_mode="rgb_array", width=480, height=360)
        frames: list = []
        agent.evaluate(episodes=1, seed=seed, env=env, frame_hook=frames.append)
        fps = int(env.metadata.get("render_fps", 30))
        path = write_video(frames, args.video, fps=fps)
        print(f"  video: {path} ({len(frames)} frames)")
        env.close()
    return 0


def _export(args: argparse.Namespace) -> int:
    from rewdecomp.export import export_policy

    path = export_policy(args.checkpoint, args.out, args.format)
    manifest = json.loads(path.read_text())
    obs = manifest["observation"]
    print(
        f"{args.checkpoint} -> {path.parent / manifest['model']} ({args.format}) and {path}: "
        f"{manifest['input']['shape'][1]} inputs ({obs['frames']} frame(s) of "
        f"{obs['frame_size']}), {manifest['output']['shape'][1]} actions"
        + (f" at {manifest['control_hz']:g} Hz" if manifest.get("control_hz") else "")
    )
    return 0


def _loop_faults(args: argparse.Namespace) -> dict:
    from rewdecomp.envs.loop_faults import SENSOR_NOISE

    faults: dict = {"latency": args.latency, "drop_rate": args.drop_rate}
    if args.sensor_noise:
        faults.update(SENSOR_NOISE)
    if args.encoder_counts:
        faults["encoder_counts"] = args.encoder_counts
    return faults


def _run_bundle(args: argparse.Namespace) -> int:
    from rewdecomp.bundle import BundleController, PolicyBundle, latency_summary

    bundle = PolicyBundle(args.bundle, threads=args.threads or 1)
    controller = BundleController(
        bundle, _loop_faults(args), control_hz=args.control_hz, realtime=args.realtime
    )
    env_id, _ = controller.env_id_and_kwargs({})
    if env_id.startswith("rewdecomp/Aida"):
        report = _bundle_trials(args, controller)
    else:
        report = _bundle_episodes(args, controller)
    report["faults"] = controller.faults.to_dict()
    report["control_hz"] = args.control_hz or bundle.control_hz
    report["inference"] = latency_summary(controller.latencies)
    report["overruns"] = controller.overruns if args.realtime else None
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    lat = report["inference"]
    print(
        f"{args.bundle}: {report['summary']}; inference p50 {lat['p50_ms']:.3f} ms, "
        f"p99 {lat['p99_ms']:.3f} ms over {lat['n']} steps"
        + (f"; {controller.overruns} overrun periods" if args.realtime else "")
    )
    return 0


def _bundle_trials(args: argparse.Namespace, controller) -> dict:
    from rewdecomp.studies.aida.challenges import TRIAL_ENV, run_trial, trials_for

    controller.env_overrides = {**TRIAL_ENV, **controller.env_overrides}
    trials = trials_for(str(args.bundle), [args.challenge], args.trials, args.seed)
    records = [run_trial(t, controller) for t in trials]
    wins = sum(r["success"] for r in records)
    falls = sum(r["fell"] for r in records)
    return {
        "summary": f"{args.challenge}: {wins}/{len(records)} successes, {falls} falls",
        "successes": wins,
        "trials": records,
    }


def _bundle_episodes(args: argparse.Namespace, controller) -> dict:
    env = controller.make_env({})
    returns = []
    for i in range(args.trials):
        obs, _ = env.reset(seed=args.seed + i)
        controller.reset(env)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(controller.act(obs, env))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    mean = float(sum(returns) / len(returns))
    return {"summary": f"{len(returns)} episodes, return {mean:.1f}", "returns": returns}


def _settings_epilog() -> str:
    """Every setting of each algorithm family, for ``train --help``."""
    from rewdecomp.training.registry import algorithm_class
    from rewdecomp.training.settings_help import describe_settings

    families: dict[type, list[str]] = {}
    for name in algorithm_names():
        families.setdefault(algorithm_class(name).Config, []).append(name)
    parts = ["settings (--set KEY=VALUE, --config FILE; `heads` and `weights` follow --algo):"]
    for config, names in families.items():
        parts.append(f"\n{config.__name__} (--algo {', '.join(names)}):\n")
        parts.append(describe_settings(config))
    return "\n".join(parts)


class _TrainHelp(argparse.RawDescriptionHelpFormatter):
    """Builds the long settings list only when ``train --help`` is asked for."""

    def format_help(self) -> str:
        return super().format_help() + "\n" + _settings_epilog() + "\n"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rewdecomp", description="Reinforcement learning with decomposed rewards."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="run a random policy on a bundled env; print per-component returns and weights m_k",
    )
    demo.add_argument("--env", default="Hopper-v5", help="a bundled env id (see `rewdecomp envs`)")
    demo.add_argument("--episodes", type=_positive_int, default=60, help="episodes to run")
    demo.add_argument("--num-envs", type=_positive_int, default=4, help="envs in the vector env")
    demo.add_argument(
        "--period", type=_positive_int, default=20, help="T: episodes between weight updates"
    )
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--sigma", choices=("std", "variance"), default="std", help="reading of sigma in m_k"
    )
    demo.set_defaults(func=_demo)

    envs = sub.add_parser("envs", help="list the bundled decompositions")
    envs.set_defaults(func=_envs)

    env_help = (
        "a Gymnasium id: bundled (`rewdecomp envs`), registered with a decomposition, an "
        "MO-Gymnasium id (mo-hopper-v5), or package.module:EnvId to import your module first"
    )
    decomp_help = (
        "package.module:NAME of a Decomposition (or a function unwrapped_env -> Decomposition) "
        "for an env rewdecomp has none for"
    )
    train = sub.add_parser(
        "train",
        help="train an agent; logs, checkpoints and metrics in --logdir",
        formatter_class=_TrainHelp,
    )
    train.add_argument(
        "--algo", choices=algorithm_names(), help="required, except with --continue-from"
    )
    train.add_argument("--env", help=f"{env_help}; required, except with --continue-from")
    train.add_argument("--decomposition", help=decomp_help)
    train.add_argument(
        "--steps", type=_positive_int, required=True, help="total env steps (a resumed run's too)"
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--logdir", help="run folder (default runs/ALGO-ENV-sSEED)")
    train.add_argument("--preset", default="tianshou", help="settings preset: tianshou or aida")
    train.add_argument("--config", help="a JSON or TOML file of config keys")
    train.add_argument(
        "--set", nargs="*", metavar="KEY=VALUE", help="config overrides, e.g. --set batch_size=64"
    )
    train.add_argument("--device", default="cpu", help="cpu or cuda")
    train.add_argument(
        "--threads", type=_positive_int, help="torch CPU threads (default: torch's choice)"
    )
    train.add_argument("--resume", action="store_true", help="continue the run in --logdir")
    train.add_argument(
        "--continue-from",
        metavar="CHECKPOINT",
        help="start --logdir from a replay learner's checkpoint (its algorithm, env, networks, "
        "buffer and counters) with --set's changes of the learning rates, noise or schedule: a "
        "fine-tuning phase; --steps counts the checkpoint's steps too",
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="evaluate a checkpoint with deterministic actions")
    ev.add_argument("checkpoint")
    ev.add_argument("--episodes", type=_positive_int, default=10)
    ev.add_argument("--seed", type=int, help="seed of the first episode")
    ev.add_argument("--video", help="render one episode to this .gif or .mp4")
    ev.add_argument("--env", help="evaluate on this env instead of the one the checkpoint records")
    ev.add_argument("--decomposition", help=f"with --env: {decomp_help}")
    ev.add_argument("--device", default="cpu")
    ev.add_argument("--threads", type=_positive_int)
    ev.add_argument("--json", action="store_true", help="print the results as JSON")
    ev.set_defaults(func=_eval)

    ex = sub.add_parser(
        "export",
        help="export a checkpoint's deterministic policy (ONNX or TorchScript) with a manifest",
    )
    ex.add_argument("checkpoint")
    ex.add_argument("--format", choices=("onnx", "torchscript"), default="onnx")
    ex.add_argument("--out", required=True, help="folder for the model and manifest.json")
    ex.set_defaults(func=_export)

    run = sub.add_parser(
        "run",
        help="drive the env from an exported policy alone (onnxruntime), with a real loop's "
        "latency and sensor noise",
    )
    run.add_argument("bundle", help="a folder written by `rewdecomp export`")
    run.add_argument(
        "--challenge",
        default="flat",
        choices=("flat", "push", "obstacle", "slope"),
        help="AIDA bundles: the harness's challenge (every setting of it)",
    )
    run.add_argument("--trials", type=_positive_int, default=10, help="trials (or episodes)")
    run.add_argument("--seed", type=int, default=1000, help="seed of the first trial")
    run.add_argument(
        "--latency", type=int, default=0, help="control periods before an action takes effect"
    )
    run.add_argument(
        "--sensor-noise",
        action="store_true",
        help="IMU noise (gyro, accelerometer, orientation; rewdecomp.envs.loop_faults)",
    )
    run.add_argument("--encoder-counts", type=int, help="quantise joint angles to 2 pi / N")
    run.add_argument("--drop-rate", type=float, default=0.0, help="share of frames lost")
    run.add_argument("--control-hz", type=float, help="run the loop at this rate instead")
    run.add_argument(
        "--realtime", action="store_true", help="keep the control period on the wall clock"
    )
    run.add_argument("--threads", type=_positive_int, help="onnxruntime threads (default 1)")
    run.add_argument("--json", action="store_true", help="print the report as JSON")
    run.set_defaults(func=_run_bundle)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, RewdecompWarning):
        print(f"rewdecomp: warning: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


_default_showwarning = warnings.showwarning


def _thread_error(args: threading.ExceptHookArgs) -> None:
    """A background writer's OSError (TensorBoard's event thread on a full disk) is reported by
    the main thread's next write, on one line; not as a second traceback here."""
    if isinstance(args.exc_value, OSError):
        return
    _default_thread_hook(args)


_default_thread_hook = threading.excepthook


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    threading.excepthook = _thread_error
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return args.func(args)
    except (TrainingStoppedError, WriteError) as exc:
        return report_stop("rewdecomp", exc)
    except RewdecompError as exc:
        print(f"rewdecomp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside a training loop, which stops itself cleanly
        print("rewdecomp: interrupted", file=sys.stderr)
        return 130
    except FloatingPointError as exc:  # NonFiniteLossError
        print(f"rewdecomp: training stopped: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # the reader went away (`rewdecomp envs | head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the flush at exit does not fail again
        return BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
