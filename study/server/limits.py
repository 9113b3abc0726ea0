"""How often one address, and everyone together, may take a new place in the study, and try an
admin token: sliding windows kept in this process's memory only (no participant's address is
written anywhere), so a flood of made-up ids cannot fill every slot in a second, nor a script
guess the admin token.

A study server behind a TLS proxy sees the participant's address through the proxy's
`X-Forwarded-For`, which uvicorn trusts from 127.0.0.1 only (docs/hosting.md). With several server
processes each counts on its own, so the limits hold per process.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ArrivalLimits:
    """New places (leases) per address per `address_seconds`, and in all per minute (0: no limit),
    and wrong admin tokens per address per `token_seconds`."""

    per_address: int = 3  # a household or a lab shares an address; a forger's script has one
    address_seconds: float = 3600.0
    per_minute: int = 300  # a study just published to a waiting pool fills 500 places in about 30 s
    wrong_tokens: int = 10
    token_seconds: float = 600.0


NO_LIMITS = ArrivalLimits(per_address=0, per_minute=0, wrong_tokens=0)  # a lab pilot: everyone is at one machine


class SlidingLimit:
    """At most `count` events per `seconds` for each key (`count` 0: no limit)."""

    def __init__(self, count: int, seconds: float, clock=time.monotonic):
        self.count, self.seconds, self.clock = count, seconds, clock
        self.events: dict[str, deque] = {}

    def wait(self, key: str) -> float:
        """0 when one more event of `key` is within the limit now, else the seconds until it is."""
        if not self.count:
            return 0.0
        now = self.clock()
        events = self.events.get(key)
        while events and events[0] <= now - self.seconds:
            events.popleft()
        if not events:
            self.events.pop(key, None)
            return 0.0
        return 0.0 if len(events) < self.count else max(events[0] + self.seconds - now, 0.001)

    def add(self, key: str) -> None:
        """Count one event of `key` now (old keys dropped now and then, so memory stays bounded)."""
        if not self.count:
            return
        if len(self.events) > 100_000:
            for stale in [k for k in self.events if self.wait(k) == 0.0]:
                self.events.pop(stale, None)
        self.events.setdefault(key, deque()).append(self.clock())

    def take_back(self, key: str) -> None:
        """Uncount the last event of `key` (an arrival that took no new place after all)."""
        events = self.events.get(key)
        if events:
            events.pop()


def minutes(seconds: float) -> int:
    """Seconds as whole minutes for a participant (at least 1)."""
    return max(1, math.ceil(seconds / 60))
