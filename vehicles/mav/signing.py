"""MAVLink 2 signing helpers (pymavlink's ``mav.signing`` state, sim-time timestamps)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.config import SigningConfig

# 2015-01-01T00:00:00Z in Unix microseconds: the MAVLink signing epoch.
SIGNING_EPOCH_UNIX_US = 1_420_070_400_000_000
# Messages a signing vehicle still accepts unsigned over UDP (MAVLink guide practice).
UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


def signing_timestamp(epoch_us: int, t_us: int) -> int:
    """Signing timestamp (10 us units since 2015-01-01) of sim time ``t_us``."""
    return max(0, (int(epoch_us) + int(t_us) - SIGNING_EPOCH_UNIX_US) // 10)


def require_signatures(parser: mavlink.MAVLink, config: SigningConfig) -> None:
    """Make ``parser`` refuse unsigned/badly signed frames except UNSIGNED_ALLOWED.

    A refused frame comes out of ``parse_buffer`` as BAD_DATA "Invalid signature".
    The parser's own timestamp starts at 0, so a new signed stream is accepted at any
    time stamp and later frames of that stream must increase (replay protection).
    """
    parser.signing.secret_key = config.secret_key
    parser.signing.link_id = config.link_id
    parser.signing.allow_unsigned_callback = _allow_unsigned


def enable_outgoing(mav: mavlink.MAVLink, config: SigningConfig) -> None:
    """Sign every frame ``mav`` packs (timestamps advanced by :func:`advance_timestamp`)."""
    mav.signing.secret_key = config.secret_key
    mav.signing.link_id = config.link_id
    mav.signing.sign_outgoing = True


def advance_timestamp(mav: mavlink.MAVLink, epoch_us: int, t_us: int) -> None:
    """Move the outgoing signing timestamp to sim time (never backwards)."""
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp(epoch_us, t_us))


def _allow_unsigned(_mav: mavlink.MAVLink, message_id: int) -> bool:
    return message_id in UNSIGNED_ALLOWED
