"""Mode guards (2.10), (2.15)-(2.20) as the mission evaluates them."""

import numpy as np
import pytest

from bridge.geometry import rotation_from_euler_zxy
from mission.lift.modes import (
    GuardParams,
    LiftMode,
    ModeObservation,
    next_mode,
    pull_tension,
    raise_tension,
)

G, MQ, ML, L = 9.81, 0.531, 0.178, 1.0
P = GuardParams(cable_length=L, load_mass=ML, quad_mass=MQ, gravity=G)
R_L0 = np.array([0.0, 0.0, 0.038])


def ob(r_q, thrust=MQ * G, r_l=R_L0, rot=np.eye(3)):
    return ModeObservation(np.asarray(r_q, float), rot, np.asarray(r_l, float), 0.038, thrust)


def test_setup_to_pull_when_cable_taut():
    assert next_mode(LiftMode.SETUP, ob([0.0, 0.0, 1.0]), P) == LiftMode.SETUP
    assert next_mode(LiftMode.SETUP, ob([0.0, 0.0, 1.038]), P) == LiftMode.PULL
    assert next_mode(LiftMode.SETUP, ob([0.0, 0.0, 1.038 - 0.005]), P) == LiftMode.PULL


def test_pull_to_raise_when_tension_exceeds_load_weight():
    top = [0.0, 0.0, 1.038]
    assert next_mode(LiftMode.PULL, ob(top, (MQ + ML) * G - 0.01), P) == LiftMode.PULL
    assert next_mode(LiftMode.PULL, ob(top, (MQ + ML) * G + 0.01), P) == LiftMode.RAISE


def test_pull_to_raise_when_load_seen_off_ground():
    lifted = R_L0 + [0.0, 0.0, 0.02]
    assert next_mode(LiftMode.PULL, ob(lifted + [0, 0, L], MQ * G + 0.5, lifted), P) == LiftMode.RAISE


def test_pull_to_setup_when_slack():
    # (2.17) T <= eps counts once the cable is no longer taut by (2.10) (2 cm short of l) ...
    assert next_mode(LiftMode.PULL, ob([0.0, 0.0, 1.018], MQ * G), P) == LiftMode.SETUP
    # ... not at full length, where hover thrust (T ~ 0) would flip Setup/Pull every step.
    assert next_mode(LiftMode.PULL, ob([0.0, 0.0, 1.038], MQ * G), P) == LiftMode.PULL
    assert next_mode(LiftMode.PULL, ob([0.0, 0.0, 0.95], MQ * G + 1.0), P) == LiftMode.SETUP


def test_raise_does_not_chatter_at_lift_off():
    # (2.20) holds at the lift-off instant; the tension condition keeps Raise.
    assert next_mode(LiftMode.RAISE, ob([0.0, 0.0, 1.038], (MQ + ML) * G + 0.01), P) == LiftMode.RAISE


def test_raise_to_pull_when_back_on_ground():
    assert next_mode(LiftMode.RAISE, ob([0.0, 0.0, 1.038], (MQ + ML) * G - 0.2), P) == LiftMode.PULL
    high = R_L0 + [0.0, 0.0, 0.3]
    assert next_mode(LiftMode.RAISE, ob(high + [0, 0, L], (MQ + ML) * G - 0.2, high), P) == LiftMode.RAISE


def test_pull_tension_closed_forms():
    # (2.15): tilted thrust F R e3 minus the weight.
    rot = rotation_from_euler_zxy(0.0, 0.3, 0.0)
    f = 8.0
    expected = np.hypot(f * np.sin(0.3), f * np.cos(0.3) - MQ * G)
    assert pull_tension(f, rot, MQ, G) == pytest.approx(expected)
    assert pull_tension(0.5 * MQ * G, np.eye(3), MQ, G) == pytest.approx(0.5 * MQ * G)
    assert pull_tension(0.5 * MQ * G, np.eye(3), MQ, G, mu=[0.0, 0.0, 1.0]) == 0.0


def test_raise_tension_closed_forms():
    assert raise_tension([0.0, 0.0, 0.0], ML, G) == pytest.approx(ML * G)
    assert raise_tension([0.0, 0.0, -G], ML, G) == pytest.approx(0.0)
    assert raise_tension([3.0, 0.0, 4.0 - G], ML, G) == pytest.approx(5.0 * ML)
