"""A benchmark against a reference commit, alternated in one invocation (``--against COMMIT``).

``skyground bench vehicles --against b90a4d7 --pairs 5`` exports the commit with ``git
archive`` into a temporary folder (removed after the comparison, also on Ctrl-C, SIGTERM
and SIGHUP), then runs, ``pairs`` times, the reference's own bench command from that folder
(its own ``PYTHONPATH``) and this checkout's, one after the other: reference, current,
reference, current, ... Load on the shared machine then falls on both alike. Each side's
JSON is read for the figures the bench names (dotted paths such as ``counts.50.bus_rtf``);
the report gives each figure's median on both sides, the ratio current / reference of the
medians, and the spread of the ratio over the pairs (each pair's current over its
reference: median, min, max), and the current side's last report whole. A ratio above 1 is
an improvement for rates (rtf), below 1 for costs (ms per step).

The reference runs its own command as it was: the ``skyground`` module where it has one,
else ``python -m bridge`` (the command before the application package existed), with only
the options its ``--help`` lists (the others are reported as ``reference_dropped_options``:
the reference measured at its own defaults there).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from bridge import application
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.stop_signals import handling


class AgainstError(RuntimeError):
    """The comparison failed: a side's bench failed or does not measure what was asked."""


class BadReference(AgainstError):
    """The comparison cannot start: no such repository or commit, a bad option."""


@dataclass(frozen=True)
class Side:
    """One side of the comparison: a source tree and the command that runs its benches.

    Attributes
    ----------
    label : str
        ``"current"`` or ``"reference"``.
    commit : str
        The commit it runs (the current side: ``HEAD``, with ``+dirty`` for local changes).
    root : Path
        The source tree, put first on ``PYTHONPATH`` and the working directory.
    command : tuple of str
        The argv before the subcommand (``python -m skyground``).
    """

    label: str
    commit: str
    root: Path
    command: tuple[str, ...]

    def run(self, argv: Sequence[str], timeout_s: float) -> subprocess.CompletedProcess:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            p for p in (str(self.root), os.environ.get("PYTHONPATH", "")) if p)}
        try:
            return subprocess.run([*self.command, *argv], cwd=self.root, env=env, capture_output=True,
                                  text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired as exc:
            raise AgainstError(f"{self.label} ({self.commit}): {' '.join(argv)} outlasted {timeout_s} s") from exc

    def bench(self, argv: Sequence[str], timeout_s: float) -> dict:
        """Run ``argv`` (a ``bench ...`` command printing JSON) and return its JSON."""
        result = self.run(argv, timeout_s)
        if result.returncode != 0:
            raise AgainstError(f"{self.label} ({self.commit}): {' '.join(argv)} exited "
                               f"{result.returncode}: {result.stderr.strip()[-600:]}")
        out = result.stdout
        try:
            return json.loads(out[out.index("{"):])  # anything printed before the JSON is not ours
        except ValueError as exc:
            raise AgainstError(f"{self.label} ({self.commit}): {' '.join(argv)} printed no JSON: "
                               f"{out.strip()[-300:]}") from exc


def source_root() -> Path:
    """The source tree this code runs from (the folder holding ``bridge/``)."""
    return Path(__file__).resolve().parents[1]


def _git(repo: Path, *args: str) -> str:
    result = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise AgainstError(f"git {' '.join(args)} in {repo}: {result.stderr.strip() or 'failed'}")
    return result.stdout.strip()


def current_side() -> Side:
    """This checkout, run with the application's own command."""
    root = source_root()
    commit = "(not a git checkout)"
    with contextlib.suppress(AgainstError, OSError):
        commit = _git(root, "rev-parse", "--short=12", "HEAD")
        if _git(root, "status", "--porcelain", "--untracked-files=no"):
            commit += "+dirty"
    return Side("current", commit, root, tuple(application.command()))


@contextlib.contextmanager
def reference_side(commit: str, repo: Path | None = None) -> Iterator[Side]:
    """``commit`` of ``repo`` (default: the repository of this checkout) exported into a
    temporary folder for the block, removed after it whatever ends it.

    Raises
    ------
    AgainstError
        ``repo`` is not a git repository or ``commit`` is not one of its commits.
    """
    repo = repo or source_root()
    if not Path(repo).is_dir():
        raise BadReference(f"--repo {repo}: no such folder")
    try:
        # the work tree's top: git archive refuses to run from an untracked folder inside it
        # (an installed copy in a virtual environment kept in the checkout)
        repo = Path(_git(repo, "rev-parse", "--show-toplevel"))
    except AgainstError as exc:
        raise BadReference(f"{repo} is not a git repository (give one with --repo)") from exc
    try:
        sha = _git(repo, "rev-parse", "--verify", "--quiet", f"{commit}^{{commit}}")
    except AgainstError as exc:
        raise BadReference(f"{commit!r} is not a commit of {repo}") from exc
    folder = Path(tempfile.mkdtemp(prefix=f"skyground-ref-{sha[:12]}-"))
    try:
        with handling(_stop):  # SIGTERM and SIGHUP end the block as Ctrl-C does: cleaned up
            archive = subprocess.Popen(["git", "-C", str(repo), "archive", sha], stdout=subprocess.PIPE)
            with tarfile.open(fileobj=archive.stdout, mode="r|") as tar:
                tar.extractall(folder, filter="data")
            if archive.wait() != 0:
                raise AgainstError(f"git archive {sha} in {repo} failed")
            yield Side("reference", sha[:12], folder, _command_of(folder))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _stop(signum: int, frame: object = None) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _command_of(root: Path) -> tuple[str, ...]:
    """The reference's command: the application's module if the tree has it, else the bus's."""
    command = application.command()
    module = command[-1]
    if not (root / module.replace(".", "/")).is_dir():
        module = "bridge"  # before the application package: ``python -m bridge run|bench``
    return (sys.executable, "-m", module)


def supported_options(side: Side, bench: Sequence[str], options: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``options`` (``--flag`` or ``--flag value``) into those ``side``'s ``bench --help``
    lists and those it does not."""
    result = side.run([*bench, "--help"], timeout_s=120.0)
    if result.returncode != 0:
        raise AgainstError(f"{side.label} ({side.commit}) has no `{' '.join(bench)}`: "
                           f"{result.stderr.strip()[-300:]}")
    kept, dropped, i = [], [], 0
    while i < len(options):
        group = [options[i]]
        if i + 1 < len(options) and not options[i + 1].startswith("--"):
            group.append(options[i + 1])
        (kept if f"{group[0]} " in result.stdout or f"{group[0]}\n" in result.stdout else dropped).extend(group)
        i += len(group)
    return kept, dropped


def pick(report: dict, path: str) -> float | None:
    """The number at dotted ``path`` of ``report``; None where the report has no such figure."""
    value = report
    for part in path.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def compare(bench: Sequence[str], options: Sequence[str], figures: Sequence[str], commit: str, pairs: int,
            repo: Path | None = None, check: Callable[[dict], None] | None = None,
            timeout_s: float = 3600.0) -> dict:
    """Run ``bench`` (``["bench", "vehicles"]``) with ``options`` on this checkout and on
    ``commit``, alternated ``pairs`` times; the figures at the dotted paths ``figures``.

    ``check`` is called on the reference's first report; it raises :class:`AgainstError`
    when the reference does not measure what was asked (a mission it does not have).
    """
    if pairs < 1:
        raise BadReference("--pairs must be >= 1")
    current = current_side()
    with reference_side(commit, repo) as reference:
        reference_options, dropped = supported_options(reference, bench, options)
        runs: dict[str, list[dict]] = {"current": [], "reference": []}
        load = []
        for pair in range(pairs):
            load.append(round(os.getloadavg()[0], 2))
            runs["reference"].append(reference.bench([*bench, *reference_options], timeout_s))
            if pair == 0 and check is not None:
                check(runs["reference"][0])
            runs["current"].append(current.bench([*bench, *options], timeout_s))
        load.append(round(os.getloadavg()[0], 2))
    return {
        "bench": " ".join(bench),
        "current": {"commit": current.commit, "command": [*current.command[1:], *bench, *options]},
        "reference": {"commit": reference.commit, "given": commit,
                      "command": [*reference.command[1:], *bench, *reference_options],
                      "reference_dropped_options": dropped},
        "pairs": pairs,
        "order": "reference then current in each pair",
        "figures": {path: _figure(path, runs) for path in figures},
        "load_average_1min": load,
        "cpus": os.cpu_count(),
        "current_last_report": runs["current"][-1],  # every figure of this checkout's bench
    }


def _figure(path: str, runs: dict[str, list[dict]]) -> dict:
    current = [pick(r, path) for r in runs["current"]]
    reference = [pick(r, path) for r in runs["reference"]]
    row: dict = {"current_runs": current, "reference_runs": reference}
    both = [(c, r) for c, r in zip(current, reference) if c is not None and r is not None and r != 0]
    for side, values in (("current", current), ("reference", reference)):
        present = [v for v in values if v is not None]
        row[f"{side}_median"] = statistics.median(present) if present else None
    if both:
        ratios = [c / r for c, r in both]
        row["ratio"] = round(row["current_median"] / row["reference_median"], 3) if row["reference_median"] else None
        row["pair_ratios"] = [round(x, 3) for x in ratios]
        row["pair_ratio_median"] = round(statistics.median(ratios), 3)
        row["pair_ratio_min"], row["pair_ratio_max"] = round(min(ratios), 3), round(max(ratios), 3)
    else:
        row["ratio"] = None  # measured on one side only
    return row


def add_against_arguments(parser) -> None:
    """``--against``, ``--pairs`` and ``--repo`` on a bench's parser."""
    parser.add_argument("--against", metavar="COMMIT",
                        help="alternate with COMMIT's own bench (reference, current, ...): medians and ratios")
    parser.add_argument("--pairs", type=int, default=5, help="with --against: alternated pairs (default 5)")
    parser.add_argument("--repo", type=Path,
                        help="with --against: the git repository holding COMMIT (default: this checkout's)")


def run_against(args, bench: Sequence[str], options: Sequence[str], figures: Sequence[str],
                check: Callable[[dict], None] | None = None) -> int:
    """The CLI side of :func:`compare`: print its JSON; the exit code (2 bad reference, 1 failed)."""
    name = f"skyground {' '.join(bench)}"
    try:
        report = compare(bench, options, figures, args.against, args.pairs, args.repo, check)
    except BadReference as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except AgainstError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt as exc:
        print(f"{name}: stopped by {exc.args[0] if exc.args else 'SIGINT'}; the reference checkout "
              "is removed", file=sys.stderr)
        return EXIT_FAILED
    print(json.dumps(report, indent=2))
    return EXIT_OK
