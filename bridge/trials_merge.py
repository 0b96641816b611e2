"""``skyground trials merge DIR...``: the shard folders of one sweep as one sweep folder.

The merged folder is a sweep folder like any other (docs/trials.md, "Output"): its
``sweep.json`` names the whole sweep, its ``seed-<S>`` folders hold every seed's run, and
the aggregate is written from them, byte-identical to the aggregate of the sweep run in one
go. So ``--resume --out MERGED`` continues it and ``trials merge MERGED`` aggregates it
again. A seed's run found in another folder is brought in file by file as hard links
(no copy of the data where the file system allows, a copy where it does not); the shards'
folders are left as they are.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from bridge.aggregate import run_error
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.trials import SWEEP_FILE, TrialsError, aggregate_folder, read_sweep, seed_folder, seed_folders, write_sweep

_IDENTITY = ("scenario", "sets", "in_process")  # what makes two shards parts of one sweep


def _identity(sweep: dict) -> str:
    return json.dumps({k: sweep.get(k) for k in _IDENTITY}, sort_keys=True)


def _link_or_copy(src: str, dst: str) -> None:
    """``shutil.copytree``'s copy function: a hard link, else (another file system) a copy."""
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _gather(folders: dict[int, Path], out_dir: Path) -> None:
    """Make ``out_dir/seed-<S>`` the run ``folders[S]`` of every seed (a completed run
    already there stays)."""
    for seed, folder in sorted(folders.items()):
        target = seed_folder(out_dir, seed)
        if not folder.is_dir() or folder.resolve() == target.resolve():
            continue
        if target.is_dir() and not target.is_symlink():
            if run_error(target) is None:
                continue
            shutil.rmtree(target)
        elif target.exists() or target.is_symlink():
            target.unlink()
        shutil.copytree(folder, target, copy_function=_link_or_copy)


def merge(dirs: list[Path], out_dir: Path, metrics=(), plot_format: str = DEFAULT_PLOT_FORMAT) -> dict:
    """Merge the shard folders ``dirs`` of one sweep into the sweep folder ``out_dir`` and
    aggregate it; return the aggregate."""
    folders: dict[int, Path] = {}
    sweeps = []
    for d in dirs:
        sweep = read_sweep(d)
        if sweep is None:
            raise TrialsError(f"{d}: not a trials folder (no {SWEEP_FILE})")
        sweeps.append(sweep)
        for seed, folder in seed_folders(d).items():
            if seed in folders and run_error(folders[seed]) is None:
                continue  # the first completed run of a seed counts
            folders[seed] = folder
    identity = {_identity(s) for s in sweeps}
    if len(identity) != 1:
        raise TrialsError(f"the folders hold different sweeps: {' / '.join(sorted(identity))}")
    _check_out(out_dir, next(iter(identity)))
    seeds = sorted(set().union(*(s.get("seeds", []) for s in sweeps)) | set(folders))
    sweep = dict(sweeps[0], seeds=seeds)
    out_dir.mkdir(parents=True, exist_ok=True)
    _gather(folders, out_dir)
    write_sweep(out_dir, sweep)
    return aggregate_folder(out_dir, seeds, sweep, metrics, plot_format)


def _check_out(out_dir: Path, identity: str) -> None:
    """Refuse an ``--out`` that is a file, another sweep's folder, or a non-empty folder of
    something else: the merge would mix its files in."""
    if out_dir.exists() and not out_dir.is_dir():
        raise TrialsError(f"merge: {out_dir}: not a folder")
    if not out_dir.is_dir() or not any(out_dir.iterdir()):
        return
    before = read_sweep(out_dir)
    if before is None:
        raise TrialsError(f"merge: {out_dir}: exists, is not empty and is not a trials folder (no {SWEEP_FILE})")
    if _identity(before) != identity:
        raise TrialsError(f"merge: {out_dir}: holds another sweep ({_identity(before)})")
