"""Why there is no domain to serve: typed, one-line errors of :func:`.artifact.compute_domain` /
:func:`.artifact.load_or_compute` (importing this module loads no scipy: the monitor catches them).

* :class:`NoUsableDomainError` — the configuration has no usable domain at all: the centre is not a
  usable design point, its cable tensions are not above the requested minimum, or the domain computed
  is smaller than a disc of :data:`MIN_RADIUS_FRACTION` of the workspace's scale (no reference could be
  held inside it, and its boundary is at the resolution of the computation);
* :class:`DomainTimeBudgetExceeded` — the computation took longer than its time budget (checked
  between its stages) and was stopped.

Both mean the same to a safety monitor: every reference is refused, with this message as the reason."""

from __future__ import annotations

#: A computed domain whose area is below π (MIN_RADIUS_FRACTION · L)², L = max_k |A_k| the distance from the
#: centre to the farthest winder, is no usable domain: 0.1 mm for the paper's 1 m winders, below any cable
#: robot's positioning accuracy (PID ω0 = 0.01 rad/s: 45 µm; C_moy = 10 N m: 0.57 mm is served).
MIN_RADIUS_FRACTION = 1e-4

#: :attr:`NoUsableDomainError.cause` values
CENTRE_UNUSABLE = "centre_unusable"
CENTRE_TENSION = "centre_tension"
AREA = "area"


class DomainUnavailableError(Exception):
    """No domain can be served for this request; ``str(error)`` is one line saying why."""


class NoUsableDomainError(DomainUnavailableError, ValueError):
    """"no usable domain: <why>" — ``cause`` is one of CENTRE_UNUSABLE, CENTRE_TENSION, AREA; ``domain`` the
    (too small) domain that was computed, for an AREA refusal, else None."""

    def __init__(self, cause: str, why: str, domain=None) -> None:
        super().__init__(f"no usable domain: {why}")
        self.cause = cause
        self.domain = domain


class DomainTimeBudgetExceeded(DomainUnavailableError, RuntimeError):
    """The computation ran past its time budget and was stopped between two stages (nothing stored)."""


__all__ = ["AREA", "CENTRE_TENSION", "CENTRE_UNUSABLE", "DomainTimeBudgetExceeded", "DomainUnavailableError",
           "MIN_RADIUS_FRACTION", "NoUsableDomainError"]
