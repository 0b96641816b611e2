"""The messages zenoh's access control refused, read from its trace log (``python -m bridge.security.refusals``).

Started with ``RUST_LOG=zenoh::net::routing::interceptor::access_control=trace``, the process
that enforces the rules (the coordinator, or ``zenohd``) logs its reasoning, not its
verdicts, and most of its "is unauthorized" lines are not refusals (zenoh 1.10):

* a message is checked against every access-control subject its connection matches, in
  turn, with one line each, until one allows it. A connection matches more than one (two
  with the rules of :mod:`bridge.security.acl` under zenoh 1.10), so a message that was let through often
  logs "X on ... is unauthorized to Put (ingress) on K" followed by "X on ... is
  authorized to Put (ingress) on K"; a refused one logs "is unauthorized" once per subject;
* when a process declares a key expression (a subscriber, a publisher, a token), zenoh
  works out every kind of message on it in advance, after "ACL (ingress): caching
  permissions for `K` ...": those lines are about messages nobody sent;
* later messages on a declared key log one line, "Using cached result: X is
  (un)authorized to ...", which is the verdict itself.

:func:`refusals` replays that logic: the verdicts of cached lines, and for the other
messages, the subject-by-subject lines grouped per message (the number of subjects a
connection matches is learnt from its advance checks). Connections are named by the
common name of their certificate.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import NamedTuple

_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_MARK = "interceptor::access_control: "
_FILL = re.compile(r"ACL \((ingress|egress)\): caching permissions for `(.+)`")
_CACHED = re.compile(r"Using cached result: (\S+) is (un)?authorized to (.+) \((ingress|egress)\) on (\S+)$")
_CHECK = re.compile(r"(\S+) on (\S+) is (un)?authorized to (.+) \((ingress|egress)\) on (\S+)$")
_ERROR = re.compile(r"(\S+) on (\S+) has an authorization error to (.+) \((ingress|egress)\) on (\S+): ")
_COMMON_NAME = re.compile(r"CertCommonName\(([^)]*)\)")


class Refusal(NamedTuple):
    """A kind of message the access control refused, and from whom."""

    name: str  # the certificate's common name (the zenoh id when the log never named it)
    message: str  # as zenoh names it: "Put", "Declare Subscriber", "Query", ...
    flow: str  # "ingress" (from that process) or "egress" (to it)
    key: str


@dataclass
class _Thread:
    fill: tuple[str, str] | None = None  # (flow, key) of advance checks under way
    run: tuple | None = None  # (zid, message, flow, key) of the consecutive check lines
    start: int = 0  # where in the log that run began
    verdicts: list[bool] = field(default_factory=list)  # their verdicts, True = authorized


@dataclass
class _Log:
    names: dict[str, str] = field(default_factory=dict)  # zid -> common name
    subjects: dict[str, int] = field(default_factory=dict)  # zid -> subjects it matches
    runs: list[tuple[int, tuple, list[bool]]] = field(default_factory=list)
    refused: list[tuple[int, tuple[str, str, str, str]]] = field(default_factory=list)

    def close(self, thread: _Thread) -> None:
        if thread.run is not None:
            if thread.fill is not None:  # one advance check: a refused one shows the subject count
                if not any(thread.verdicts):
                    zid = thread.run[0]
                    self.subjects[zid] = max(self.subjects.get(zid, 0), len(thread.verdicts))
            else:
                self.runs.append((thread.start, thread.run, thread.verdicts))
        thread.run, thread.verdicts = None, []


def _message_lines(lines: Iterable[str]) -> Iterator[tuple[int, str, str]]:
    for number, line in enumerate(lines):
        line = _ANSI.sub("", line).rstrip("\n")
        at = line.find(_MARK)
        thread = _THREAD.search(line)
        if at >= 0 and thread:
            yield number, thread.group(1), line[at + len(_MARK):]


def refusals(lines: Iterable[str]) -> Counter[Refusal]:
    """How many messages of each kind the access control refused, in the order first seen."""
    log, threads = _Log(), {}
    for number, thread_id, text in _message_lines(lines):
        thread = threads.setdefault(thread_id, _Thread())
        fill, cached, check, error = (_FILL.match(text), _CACHED.match(text), _CHECK.match(text),
                                      _ERROR.match(text))
        if check:
            zid, subject, un, message, flow, key = check.groups()
            common_name = _COMMON_NAME.search(subject)
            if common_name:
                log.names.setdefault(zid, common_name.group(1))
            run = (zid, message, flow, key)
            if thread.fill is not None and thread.fill != (flow, key):
                log.close(thread)
                thread.fill = None
            if run != thread.run:
                log.close(thread)
                thread.run, thread.start = run, number
            thread.verdicts.append(un is None)
            continue
        log.close(thread)
        thread.fill = fill.groups() if fill else None
        if cached and cached.group(2):
            zid, _, message, flow, key = cached.groups()
            log.refused.append((number, (zid, message, flow, key)))
        elif error:
            zid, _, message, flow, key = error.groups()
            log.refused.append((number, (zid, message, flow, key)))
    for thread in threads.values():
        log.close(thread)
    known = max(log.subjects.values(), default=1)
    for start, run, verdicts in log.runs:
        subjects, pending = log.subjects.get(run[0], known), 0
        for authorized in verdicts:  # a refused message: one "unauthorized" per subject
            pending = 0 if authorized else pending + 1
            if pending == subjects:
                log.refused.append((start, run))
                pending = 0
        if pending:  # fewer lines than subjects: still nothing let it through
            log.refused.append((start, run))
    return Counter(Refusal(log.names.get(zid, zid), message, flow, key)
                   for _, (zid, message, flow, key) in sorted(log.refused, key=lambda item: item[0]))


def main(argv: list[str] | None = None) -> int:
    """Print one line per kind of refused message: who, how many, what, on which key."""
    parser = argparse.ArgumentParser(
        prog="python -m bridge.security.refusals",
        description="List the messages zenoh's access control refused, from the trace log of the "
                    "process that enforces it (RUST_LOG=zenoh::net::routing::interceptor::access_control=trace).")
    parser.add_argument("logs", nargs="*", help="log files (standard input without any)")
    args = parser.parse_args(argv)
    try:
        if args.logs:
            counts = Counter()
            for path in args.logs:
                with open(path, errors="replace") as f:
                    counts.update(refusals(f))
        else:
            counts = refusals(sys.stdin)
    except OSError as exc:
        print(f"refusals: {exc}", file=sys.stderr)
        return 2
    for refusal, count in counts.items():
        print(f"{refusal.name}: {count} x {refusal.message} ({refusal.flow}) on {refusal.key}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
