"""Zenoh access control generated from a scenario (``access_control`` of a zenoh config).

Whoever every participant connects to (the coordinator's own session in router mode, or
the zenoh router of ``docker/``) applies these rules to what arrives from each process,
matched by the common name of the certificate it authenticated with:

* a participant may put only on the data keys it declared (``publishes``, where its
  messages are mirrored for observers) and on its own ``clock/done/<name>``; it may
  subscribe only to ``clock/tick`` and the keys it declared (``subscribes``), query
  ``clock/join`` and hold the liveliness token ``alive/<name>``;
* only the coordinator puts on ``clock/tick``, subscribes to the dones, answers joins;
* an observer may only subscribe, to data keys (not to the clock);
* everything else is denied (``default_permission: "deny"``), to anyone, certificate or not.

Zenoh cannot see inside a done: the messages a done carries are checked by the
coordinator against the same declarations (:mod:`bridge.security.declared`).
"""

from __future__ import annotations

from bridge.schemas.keys import ALIVE, DATA_ROOTS, DONE, JOIN, ROOT, TICK
from bridge.security.certs import COORDINATOR, OBSERVER

# the data key families an observer may read (bridge.schemas.keys); never the clock
OBSERVER_KEYS = tuple(f"{root}/**" for root in DATA_ROOTS)
_EVERY_MESSAGE = ["put", "delete", "declare_subscriber", "declare_queryable", "query", "reply",
                  "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]


def _rule(rule_id: str, messages: list[str], keys: list[str]) -> dict:
    return {"id": rule_id, "messages": messages, "flows": ["ingress"], "permission": "allow",
            "key_exprs": sorted(dict.fromkeys(keys))}


def access_control(declared: dict[str, tuple[tuple[str, ...], tuple[str, ...]]], run_id: str = "*") -> dict:
    """The ``access_control`` table for a run.

    Parameters
    ----------
    declared : dict
        Participant name -> (publishes, subscribes), keys relative to the run prefix.
    run_id : str
        The run's id, or ``"*"`` for a router shared by every run made with these
        certificates (its configuration is written before any run id exists).
    """
    prefix = f"{ROOT}/{run_id}"

    def absolute(keys) -> list[str]:
        return [f"{prefix}/{key}" for key in keys]

    rules, subjects, policies = [], [], []

    def grant(name: str, granted: list[dict]) -> None:
        subjects.append({"id": f"cn:{name}", "cert_common_names": [name]})
        rules.extend(granted)
        policies.append({"id": f"policy:{name}", "rules": [r["id"] for r in granted], "subjects": [f"cn:{name}"]})

    for name, (publishes, subscribes) in sorted(declared.items()):
        grant(name, [
            _rule(f"{name}:put", ["put"], absolute([*publishes, DONE(name)])),
            _rule(f"{name}:subscribe", ["declare_subscriber"], absolute([TICK, *subscribes])),
            _rule(f"{name}:join", ["query"], absolute([f"{JOIN}/{name}"])),
            _rule(f"{name}:alive", ["liveliness_token"], absolute([ALIVE(name)])),
        ])
    grant(COORDINATOR, [
        _rule(f"{COORDINATOR}:put", ["put"], absolute([TICK])),
        _rule(f"{COORDINATOR}:subscribe", ["declare_subscriber"], absolute([DONE.any])),
        _rule(f"{COORDINATOR}:join", ["declare_queryable", "reply"], absolute([f"{JOIN}/**"])),
        _rule(f"{COORDINATOR}:alive", ["declare_liveliness_subscriber", "liveliness_query"],
              absolute([ALIVE.any])),
    ])
    grant(OBSERVER, [_rule(f"{OBSERVER}:subscribe", ["declare_subscriber"], absolute(OBSERVER_KEYS))])
    # What the enforcing process forwards to anyone was let in by the rules above.
    rules.append({"id": "forward", "messages": _EVERY_MESSAGE, "flows": ["egress"], "permission": "allow",
                  "key_exprs": [f"{prefix}/**"]})
    subjects.append({"id": "anyone"})
    policies.append({"id": "policy:forward", "rules": ["forward"], "subjects": ["anyone"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}
