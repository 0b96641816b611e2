"""MAVLink 2 signing helpers (pymavlink's ``mav.signing`` state, sim-time timestamps)."""

from __future__ import annotations

import functools
from collections.abc import Callable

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
    Only a frame whose signature verifies moves its stream's timestamp (see
    :func:`_keep_stamps_of_refused_frames`).
    """
    parser.signing.secret_key = config.secret_key
    parser.signing.link_id = config.link_id
    parser.signing.allow_unsigned_callback = _allow_unsigned
    parser.check_signature = _keep_stamps_of_refused_frames(parser.check_signature, parser.signing)


def enable_outgoing(mav: mavlink.MAVLink, config: SigningConfig) -> None:
    """Sign every frame ``mav`` packs (timestamps advanced by :func:`advance_timestamp`)."""
    mav.signing.secret_key = config.secret_key
    mav.signing.link_id = config.link_id
    mav.signing.sign_outgoing = True


def advance_timestamp(mav: mavlink.MAVLink, epoch_us: int, t_us: int) -> None:
    """Move the outgoing signing timestamp to sim time (never backwards)."""
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp(epoch_us, t_us))


SignatureCheck = Callable[[bytearray, int, int], bool]


def _keep_stamps_of_refused_frames(check_signature: SignatureCheck,
                                   signing: mavlink.MAVLinkSigning) -> SignatureCheck:
    """Wrap pymavlink's ``check_signature`` so a refused frame leaves its stream's timestamp.

    pymavlink 2.4.50 records a frame's timestamp for its (link id, system id, component id)
    stream before comparing the signature, so one forged frame with a station's ids and a
    far-future timestamp would make that station's real frames look like replays (and keep
    a new station from ever being verified). pymavlink's own check still decides (its
    SHA-256, replay and new-stream rules); the wrapper only restores the stream's entry
    when that check fails.
    """
    missing = object()

    @functools.wraps(check_signature)
    def check(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        stream = (msgbuf[-13], src_system, src_component)  # link id precedes the timestamp
        before = signing.stream_timestamps.get(stream, missing)
        if check_signature(msgbuf, src_system, src_component):
            return True
        if before is missing:
            signing.stream_timestamps.pop(stream, None)
        else:
            signing.stream_timestamps[stream] = before
        return False

    return check


def _allow_unsigned(_mav: mavlink.MAVLink, message_id: int) -> bool:
    return message_id in UNSIGNED_ALLOWED
