"""Telemetry logs (.tlog): what QGC, MAVProxy, MAVExplorer and mavlogdump read.

Each record is an 8-byte big-endian Unix timestamp in microseconds followed by one raw
MAVLink frame. Stamps are ``epoch_us + t_us`` (a fixed epoch from the config plus sim
time), so a run's tlog is byte-identical however fast it ran.
"""

from __future__ import annotations

import struct
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

from vehicles.mav.config import DEFAULT_EPOCH_US


def tlog_record(t_us: int, frame: bytes, epoch_us: int = DEFAULT_EPOCH_US) -> bytes:
    """One .tlog record: ``>Q`` stamp (Unix us) + the frame bytes."""
    return struct.pack(">Q", int(epoch_us) + int(t_us)) + bytes(frame)


class TlogWriter:
    """Append MAVLink frames with sim-time stamps to a .tlog file (context manager).

    Parameters
    ----------
    path : str or Path
        File to create (truncated if present).
    epoch_us : int
        Unix time, us, of sim time 0.
    """

    def __init__(self, path: str | Path, epoch_us: int = DEFAULT_EPOCH_US) -> None:
        self.path = Path(path)
        self.epoch_us = int(epoch_us)
        self._file: BinaryIO | None = open(self.path, "wb")
        self.records = 0

    def write(self, t_us: int, frame: bytes) -> None:
        """Log one frame at sim time ``t_us``."""
        if self._file is None:
            raise ValueError(f"{self.path} is closed")
        self._file.write(tlog_record(t_us, frame, self.epoch_us))
        self.records += 1

    def write_all(self, t_us: int, frames: list[bytes]) -> None:
        """Log several frames at the same sim time, in order."""
        for frame in frames:
            self.write(t_us, frame)

    def flush(self) -> None:
        """Push buffered records to the OS so a crash leaves a readable log."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
