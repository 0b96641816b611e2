"""python -m mission.lift.compare counts, seed by seed, where the dissertation's claims hold."""

from __future__ import annotations

import json

from mission.lift.compare import main


def _sweep(root, name, seeds, **metrics):
    folder = root / name
    folder.mkdir(parents=True)
    aggregate = {"seeds": seeds, "metrics": {f"participants.lift.{k}": {"values": v} for k, v in metrics.items()}}
    (folder / "aggregate.json").write_text(json.dumps(aggregate))


def _exp1(root, name="lift", **changes):
    metrics = {
        "max_quad_pos_error_m[0]": [0.03, 0.06], "max_quad_pos_error_m[1]": [0.02, 0.02],
        "max_quad_pos_error_m[2]": [0.02, 0.02], "final_load_error_m[0]": [0.0, 0.0],
        "final_load_error_m[1]": [0.0, 0.0], "final_load_error_m[2]": [0.0, 0.0],
        "lifted": [True, True], "mode_switches": [12, 3], "estimated_mass_kg": [0.71, 0.80],
        "raise_after_start_s": [4.0, 5.0], "max_load_swing_m[0]": [0.05, 0.05], "max_load_swing_m[1]": [0.04, 0.04],
    }
    metrics.update(changes)
    _sweep(root, name, [0, 1], **metrics)


def test_claims_are_counted_by_seed_with_the_failing_seeds_named(tmp_path, capsys):
    _exp1(tmp_path)
    _sweep(tmp_path, "lift-no-switching", [0, 1], raise_after_start_s=[7.0, 4.0])
    _sweep(tmp_path, "lift-ideal", [0], **{"max_quad_pos_error_m[0]": [0.008], "max_quad_pos_error_m[1]": [0.008],
                                            "mode_switches": [4]})
    assert main([str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    by_text = {c["claim"]: c for c in report["claims"]}
    tracking = next(c for t, c in by_text.items() if "1-5 cm" in t)
    assert (tracking["holds"], tracking["fails_for_seeds"]) == (1, [1])        # x = 6 cm
    assert next(c for t, c in by_text.items() if "twice ideal" in t)["holds"] == 2
    assert next(c for t, c in by_text.items() if "chatter" in t)["fails_for_seeds"] == [1]
    assert next(c for t, c in by_text.items() if "within 5 %" in t)["fails_for_seeds"] == [1]
    assert next(c for t, c in by_text.items() if "raises later" in t)["fails_for_seeds"] == [1]
    assert set(report["missing"]) == {"lift-no-viapoint", "lift-unknown-mass", "lift-no-estimator"}


def test_a_folder_without_sweeps_is_refused(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "no sweep of lift" in capsys.readouterr().err
