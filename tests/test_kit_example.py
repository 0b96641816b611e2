"""The flight kit's example mission (docs/sdk.md): the documented code is the bundled one,
imports only the SDK and the kit, and flies its square and lands on the in-process bus."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import load

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "mission" / "square.py"
CORNER_TOLERANCE_M = 0.15   # 3-D distance of the closest pose to each corner at flight height
PAD_TOLERANCE_M = 0.3       # horizontal distance of the touchdown from the pad (AUTO_LAND drifts)


def _documented_example() -> str:
    text = (ROOT / "docs" / "sdk.md").read_text()
    section = text[text.index("## A flying mission"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_documented_example_is_the_bundled_one_and_short():
    code = EXAMPLE.read_text()
    assert _documented_example() == code
    assert len(code.splitlines()) < 60


def test_the_example_imports_only_the_sdk_the_kit_and_numpy():
    modules = set()
    for node in ast.walk(ast.parse(EXAMPLE.read_text())):
        if isinstance(node, ast.ImportFrom):
            modules.add(node.module)
        elif isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
    outside = {m for m in modules if not m.startswith(("bridge.", "mission.kit.")) and m not in ("dataclasses", "numpy")}
    assert not outside, outside
    assert any(m.startswith("mission.kit.") for m in modules)


@pytest.mark.slow
def test_the_square_is_flown_through_its_corners_and_the_vehicle_lands(tmp_path):
    scenario = load("square")
    outcome = LocalBus(scenario, tmp_path).run()
    assert outcome.error is None
    mission = outcome.summary["participants"]["square"]
    assert mission["refused_commands"] == [] and mission["landed"] is True
    track = np.genfromtxt(tmp_path / "quad1.csv", delimiter=",", names=True)
    position = np.column_stack([track["x_m"], track["y_m"], track["z_m"]])
    pad = position[0]
    params = next(p.params for p in scenario.participants if p.name == "square")
    side, height = params["side_m"], params["height_m"]
    t = track["t_s"]
    flying_from = t[np.argmax(position[:, 2] >= height - 0.05)]
    for k, (east, north) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]):
        corner = pad + [side * east, side * north, height]
        due = flying_from + k * params["leg_s"]          # the leg's minimum-jerk move ends here
        window = (t > due - 0.5) & (t < due + 1.0)
        closest = np.linalg.norm(position[window] - corner, axis=1).min()
        assert closest < CORNER_TOLERANCE_M, f"corner {k} {corner}: {closest:.3f} m"
    assert track["armed"][-1] == 0 and track["on_ground"][-1] == 1
    assert np.linalg.norm(position[-1, :2] - pad[:2]) < PAD_TOLERANCE_M
    assert position[-1, 2] < 0.05
