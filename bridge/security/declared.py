"""The keys each participant of a scenario declares, and the check of a done's messages.

A participant's ``publishes`` and ``subscribes`` may depend on its parameters
(``mav/<system_id>/in``), so they are read from the participant itself: each one is
created as the runner creates it, in a throw-away folder, and closed at once. The
zenoh access control (:mod:`bridge.security.acl`) and the coordinator's check of every
done (:class:`DoneKeys`) both come from this one reading.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import zenoh

from bridge.modules import load_participant_module
from bridge.participant import Mounted, create_context
from bridge.scenario import Scenario
from bridge.schemas.clock import SchemaError, decode_messages

Declared = dict[str, tuple[tuple[str, ...], tuple[str, ...]]]  # name -> (publishes, subscribes)


def declared_keys(scenario: Scenario) -> Declared:
    """Every participant's expanded (publishes, subscribes), relative to the run prefix."""
    declared: Declared = {}
    with tempfile.TemporaryDirectory(prefix="skyground-keys-") as tmp:
        for spec in scenario.participants:
            module = load_participant_module(spec.module, spec.module_dir)
            context = create_context(module, spec.name, spec.params, seed=scenario.seed,
                                     step_us=scenario.step_us, out_dir=Path(tmp) / spec.name,
                                     scenario=scenario.name,
                                     participants=tuple(p.name for p in scenario.participants))
            context.out_dir.mkdir()
            mounted = Mounted(module, context)
            try:
                declared[spec.name] = (mounted.publishes, mounted.subscribes)
            finally:
                mounted.close()
    return declared


class DoneKeys:
    """Whether the messages inside a done are on keys its sender declared.

    Zenoh's access control decides who may put on ``clock/done/<name>``; what that done
    carries it cannot see, so the coordinator looks (only in a secure run).
    """

    def __init__(self, declared: Declared) -> None:
        self.publishes = {name: pubs for name, (pubs, _) in declared.items()}
        self._declared = {name: tuple(zenoh.KeyExpr(k) for k in pubs) for name, pubs in self.publishes.items()}
        self._known: dict[tuple[str, str], bool] = {}

    def unexpected(self, name: str, publishes) -> list[str]:
        """The keys a joining ``name`` declares beyond what the scenario's reading of it
        gave (other code or parameters on its host: its dones would all be refused)."""
        return sorted(set(publishes) - set(self.publishes.get(name, ())))

    def undeclared(self, name: str, n_messages: int, block: bytes) -> str | None:
        """The first key of the block that ``name`` did not declare (or why the block is
        unreadable), None when every message is on a declared key."""
        try:
            messages = decode_messages(name, block, n_messages)
        except SchemaError as exc:
            return f"an unreadable message block ({exc})"
        for message in messages:
            ok = self._known.get((name, message.key))
            if ok is None:
                try:
                    expr = zenoh.KeyExpr(message.key)
                    ok = any(decl.includes(expr) for decl in self._declared.get(name, ()))
                except zenoh.ZError:
                    ok = False
                self._known[(name, message.key)] = ok
            if not ok:
                return repr(message.key)
        return None
