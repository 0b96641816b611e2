"""The ``skyground trials`` subcommand: run a sweep, or ``merge`` the folders of its shards."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.figure_files import add_plot_format_argument
from bridge.trials import (
    Executor,
    LocalJobs,
    SweepPlan,
    TrialsError,
    TrialsLost,
    aggregate_folder,
    check_plan,
    parse_seeds,
    parse_shard,
    run_sweep,
    shard_seeds,
)
from bridge.trials_merge import merge

USAGE = """skyground trials SCENARIO --seeds SEEDS [--jobs J] [--dask SCHEDULER] [--shard K/N] [--resume]
                         [--set KEY=VALUE ...]
       skyground trials merge DIR... [--out OUT]"""


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))  # what a cluster's cgroup grants, not the node's count
    except AttributeError:
        return os.cpu_count() or 1


def add_trials_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "trials", help="run a scenario over many seeds and aggregate the runs (docs/trials.md)",
        usage=USAGE, description="Run SCENARIO once per seed, in parallel, and aggregate the runs; "
        "or `merge DIR...` the folders of a sharded sweep into one aggregate.")
    parser.add_argument("scenario", help="bundled scenario name or TOML file; or `merge`")
    parser.add_argument("dirs", nargs="*", type=Path, help="with `merge`: the shards' folders")
    parser.add_argument("--seeds", help="seeds to run: 0-19, 1,4,7 or 0-4,10")
    parser.add_argument("--jobs", type=int, help="trials at a time (default: the core count; with --dask, "
                        "the cluster's worker threads)")
    parser.add_argument("--dask", metavar="SCHEDULER", help="run the trials as tasks on the Dask cluster of this "
                        "scheduler (tcp://HOST:8786); the workers must see --out at the same path")
    parser.add_argument("--shard", default="1/1", help="K/N: run every N-th seed from the K-th (job arrays)")
    parser.add_argument("--out", type=Path, help="sweep folder (default runs/<scenario>-trials-<stamp>); "
                        "with merge: where the aggregate goes (default: the one DIR)")
    parser.add_argument("--resume", action="store_true",
                        help="continue a sweep in --out: skip the seeds whose run completed")
    parser.add_argument("--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field for every trial")
    parser.add_argument("--in-process", action="store_true", help="run each trial on the in-process bus")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds a trial may take (default 3600)")
    parser.add_argument("--metrics", action="append", default=[], metavar="PATTERN",
                        help="metrics to plot (fnmatch pattern, repeatable; default: the first six that vary)")
    add_plot_format_argument(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress line")
    parser.set_defaults(handler=run)
    return parser


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt  # a scheduler's SIGTERM (scancel, time limit) stops trials as Ctrl-C does


def _run_sweep(args) -> int:
    if args.dirs:
        raise TrialsError(f"unexpected arguments: {' '.join(map(str, args.dirs))}")
    if not args.seeds:
        raise TrialsError("--seeds is required, e.g. --seeds 0-19")
    seeds = parse_seeds(args.seeds)
    shard = parse_shard(args.shard)
    name = Path(args.scenario).stem
    out = args.out or Path("runs") / f"{name}-trials-{time.strftime('%Y%m%d-%H%M%S')}"
    plan = SweepPlan(scenario=args.scenario, assignments=tuple(args.assignments), in_process=args.in_process,
                     seeds=tuple(seeds), mine=tuple(shard_seeds(seeds, shard)), out_dir=out,
                     timeout_s=args.timeout, resume=args.resume, shard=shard, plot_format=args.plot_format)
    check_plan(plan)
    progress = not args.no_progress and sys.stderr.isatty()
    if args.dask is None:
        code = _run_interruptible(plan, LocalJobs(_cores() if args.jobs is None else args.jobs), progress)
    else:
        from bridge.trials_dask import DaskJobs, connect

        try:
            client = connect(args.dask)
        except KeyboardInterrupt:
            print(f"skyground trials: interrupted while connecting to {args.dask}; nothing ran", file=sys.stderr)
            return EXIT_FAILED
        with client:
            code = _run_interruptible(plan, DaskJobs(client, args.jobs), progress)
    if code != EXIT_OK:
        return code
    return _report(aggregate_folder(out, plan.mine, plan.sweep, args.metrics, args.plot_format), out)


def _run_interruptible(plan: SweepPlan, executor: Executor, progress: bool) -> int:
    """Run the sweep; EXIT_FAILED if it was interrupted (Ctrl-C, SIGTERM) or lost its trials, else EXIT_OK."""
    # Installed explicitly: a process started in the background of a non-interactive shell
    # inherits SIGINT ignored, and Python then never turns Ctrl-C into KeyboardInterrupt.
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        run_sweep(plan, progress, executor)
    except (KeyboardInterrupt, TrialsLost) as exc:
        why = exc if isinstance(exc, TrialsLost) else "interrupted"
        print(f"skyground trials: {why}; `--resume --out {plan.out_dir}` runs what is unfinished", file=sys.stderr)
        return EXIT_FAILED
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return EXIT_OK


def _report(aggregate: dict, out: Path) -> int:
    for failure in aggregate["failed"]:
        print(f"skyground trials: seed {failure['seed']} failed: {failure['error']}", file=sys.stderr)
    done, failed = len(aggregate["seeds"]), len(aggregate["failed"])
    print(f"{out}  ({done + failed} trials: {done} completed, {failed} failed; "
          f"{len(aggregate['metrics'])} metrics, {len(aggregate['timeseries'])} time series)")
    return EXIT_FAILED if failed else EXIT_OK


def _merge(args) -> int:
    if not args.dirs:
        raise TrialsError("merge: name the shards' folders: skyground trials merge DIR...")
    missing = [d for d in args.dirs if not d.is_dir()]
    if missing:
        raise TrialsError(f"merge: {missing[0]}: no such folder")
    if args.out is None and len(args.dirs) > 1:
        raise TrialsError("merge: several folders need --out for the merged aggregate")
    out = args.out or args.dirs[0]
    return _report(merge(list(args.dirs), out, args.metrics, args.plot_format), out)


def run(args) -> int:
    try:
        return _merge(args) if args.scenario == "merge" else _run_sweep(args)
    except TrialsError as exc:
        print(f"skyground trials: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
