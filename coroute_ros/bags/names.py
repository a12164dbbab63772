"""Which topics a mission bag records, by name: the namespace resolution and the per-agent patterns.

The names themselves come from the caller (ros/interfaces.py, the one place that defines them); this
module only puts them under a namespace and recognises per-agent names such as `coroute/uav3/path`.
"""
from __future__ import annotations

import re

from ..problem.errors import InputError

_TOKEN = r"[A-Za-z][A-Za-z0-9_]*"
AGENT = "{agent}"  # placeholder in a per-agent name template


def validate_namespace(namespace: str, field: str = "--namespace") -> str:
    """A ROS namespace, absolute ('/', '/team_a', '/a/b'); 'team_a' is read as '/team_a'."""
    ns = "/" + namespace.strip("/") if namespace not in ("", "/") else "/"
    if ns != "/" and not all(re.fullmatch(_TOKEN, tok) and "__" not in tok for tok in ns[1:].split("/")):
        raise InputError(field, f"not a ROS namespace (tokens: a letter, then letters, digits, '_'): {namespace!r}")
    return ns


def resolve(namespace: str, name: str) -> str:
    """The absolute topic name: absolute names stay, relative ones go under the namespace."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"


class TopicSelection:
    """The topics of one mission: fixed names (known before they appear) and per-agent templates
    (discovered as agents join). `fixed`: name -> message type; `per_agent`: templates with {agent}."""

    def __init__(self, namespace: str, fixed: dict, per_agent: list):
        self.namespace = validate_namespace(namespace)
        self.fixed = {resolve(self.namespace, name): msgtype for name, msgtype in fixed.items()}
        self._patterns = []
        for template in per_agent:
            head, sep, tail = resolve(self.namespace, template).partition(AGENT)
            if not sep:
                raise ValueError(f"per-agent template without {AGENT}: {template!r}")
            self._patterns.append(re.compile(re.escape(head) + f"({_TOKEN})" + re.escape(tail)))

    def wants(self, name: str) -> bool:
        return name in self.fixed or any(p.fullmatch(name) for p in self._patterns)

    def agent_of(self, name: str) -> str | None:
        for p in self._patterns:
            m = p.fullmatch(name)
            if m:
                return m.group(1)
        return None
