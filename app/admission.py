"""Admission to the planner: a fixed number of slots, shared fairly between tenants, and never
a wait past the request's own budget.

Planning is CPU-bound, so the service plans at most PLANNER_PLANNING_CONCURRENCY requests at
once (more would only slow each one down until its budget runs out). Of those slots a tenant
holds at most PLANNER_PLANNING_CONCURRENCY_PER_TENANT, so one tenant saturating the planner
always leaves a slot to the others; and when a slot frees, it goes to the waiting tenant with
the fewest requests planning (first come, first served within a tenant and between equals), so
a short request of a quiet tenant never queues behind a busy tenant's backlog. A request waits
only as long as its budget allows; then it answers 503 `planner_busy` with Retry-After, the
time by which some slot it could take will have freed (every holder ends by its own deadline).
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from app.errors import PlannerBusy


@dataclass(eq=False)
class _Ticket:
    tenant: str
    deadline_s: float
    """When the request must have answered (time.monotonic)."""
    order: int
    granted: bool = False


@dataclass
class PlanningGate:
    """`slots` planning slots, at most `per_tenant` of them held by any one tenant."""

    slots: int
    per_tenant: int
    _lock: threading.Condition = field(default_factory=threading.Condition, repr=False)
    _holders: list[_Ticket] = field(default_factory=list, repr=False)
    _waiting: list[_Ticket] = field(default_factory=list, repr=False)
    _arrivals: Iterator[int] = field(default_factory=itertools.count, repr=False)

    def __post_init__(self) -> None:
        if self.slots < 1 or self.per_tenant < 1:
            raise ValueError("slots and per_tenant must be >= 1")

    @contextmanager
    def slot(self, tenant: str, wait_until_s: float, deadline_s: float) -> Iterator[None]:
        """Hold a slot while planning. Waits until `wait_until_s` (time.monotonic) at the
        latest, then raises PlannerBusy; `deadline_s` is when this request will have let go
        of its slot, which tells later requests when to retry."""
        ticket = self._admit(tenant, wait_until_s, deadline_s)
        try:
            yield
        finally:
            with self._lock:
                self._holders.remove(ticket)
                self._grant()

    def in_flight(self, tenant: str | None = None) -> int:
        """Requests planning now (of `tenant`, or of every tenant)."""
        with self._lock:
            return sum(tenant is None or t.tenant == tenant for t in self._holders)

    def _admit(self, tenant: str, wait_until_s: float, deadline_s: float) -> _Ticket:
        with self._lock:
            ticket = _Ticket(tenant, deadline_s, next(self._arrivals))
            self._waiting.append(ticket)
            self._grant()
            while not ticket.granted:
                left_s = wait_until_s - time.monotonic()
                if left_s <= 0:
                    self._waiting.remove(ticket)
                    self._grant()
                    raise PlannerBusy(
                        "every planning slot this request may take stayed busy for as long "
                        "as its time budget allowed; retry after Retry-After",
                        headers={"Retry-After": str(self._retry_after_s(tenant))},
                    )
                self._lock.wait(left_s)
            return ticket

    def _grant(self) -> None:
        """Hand free slots to waiting requests: the tenant with the fewest requests planning
        first, then the earliest arrival. Called with the lock held."""
        granted = False
        while len(self._holders) < self.slots:
            counts = {t.tenant: 0 for t in self._waiting}
            for holder in self._holders:
                if holder.tenant in counts:
                    counts[holder.tenant] += 1
            eligible = [t for t in self._waiting if counts[t.tenant] < self.per_tenant]
            if not eligible:
                break
            ticket = min(eligible, key=lambda t: (counts[t.tenant], t.order))
            self._waiting.remove(ticket)
            ticket.granted = True
            self._holders.append(ticket)
            granted = True
        if granted:
            self._lock.notify_all()

    def _retry_after_s(self, tenant: str) -> int:
        """Whole seconds until a slot this tenant could take frees at the latest: its own
        holders' deadlines when it is at its share, else every holder's."""
        own = [t for t in self._holders if t.tenant == tenant]
        blocking = own if len(own) >= self.per_tenant else self._holders
        if not blocking:
            return 1
        soonest = min(t.deadline_s for t in blocking) - time.monotonic()
        return max(1, math.ceil(soonest))
