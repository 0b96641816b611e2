"""One timed ``skyground run`` for the mission benchmarks (``skyground bench missions``)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_run(scenario: str, sim_s: float, *options: str, timeout_s: float = 1200.0) -> tuple[dict, float]:
    """Run ``scenario`` for ``sim_s`` simulated seconds in a temporary folder.

    ``options`` are further ``skyground run`` arguments (``--in-process``, ``--set k=v``).
    Returns its summary.json and the command's wall time, s.

    Raises
    ------
    RuntimeError
        If the run exits non-zero, with the end of its stderr.
    """
    with tempfile.TemporaryDirectory(prefix="skyground-bench-") as tmp:
        out = Path(tmp) / "run"
        start = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "bridge", "run", scenario, "--out", str(out),
                                 "--duration", str(sim_s), "--no-progress", *options],
                                capture_output=True, text=True, timeout=timeout_s)
        wall = time.perf_counter() - start
        if result.returncode != 0:
            raise RuntimeError(f"{scenario} run failed: {result.stderr.strip()[-400:]}")
        return json.loads((out / "summary.json").read_text()), wall
