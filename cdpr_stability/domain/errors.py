"""Why there is no domain to serve: typed, one-line errors of :func:`.artifact.compute_domain` /
:func:`.artifact.load_or_compute` (importing this module loads no scipy: the monitor catches them).

* :class:`NoUsableDomainError` — the configuration has no usable domain at all: the centre is not a
  usable design point, its cable tensions are not above the requested minimum, or the domain does not
  contain the disc of :data:`MIN_RADIUS_FRACTION` of the farthest winder's distance about the centre (no
  reference could be held inside it, and its boundary is at the resolution of the computation): the
  plant's own criterion (:func:`~cdpr_stability.model.design_point.check_design_point`, condition 5);
* :class:`DomainTimeBudgetExceeded` — the computation took longer than its time budget (checked
  between its stages) and was stopped.

Both mean the same to a safety monitor: every reference is refused, with this message as the reason.
(The model layer defines the disc, so this module loads the model, and with it scipy's LAPACK wrappers.)"""

from __future__ import annotations

# A domain whose inradius about the centre (min over its boundary of |q|) is below MIN_RADIUS_FRACTION · L,
# L = max_k |A_k|, is no usable domain: the plant refuses the same configurations by the same disc
# (0.1 mm for the paper's 1 m winders; PID ω0 = 0.01 rad/s: 45 µm is refused, C_moy = 10 N m: 0.57 mm served).
from ..model.design_point import MIN_RADIUS_FRACTION

#: :attr:`NoUsableDomainError.cause` values
CENTRE_UNUSABLE = "centre_unusable"
CENTRE_TENSION = "centre_tension"
MIN_RADIUS = "min_radius"


class DomainUnavailableError(Exception):
    """No domain can be served for this request; ``str(error)`` is one line saying why."""


class NoUsableDomainError(DomainUnavailableError, ValueError):
    """"no usable domain: <why>" (or ``why`` itself when it says so) — ``cause`` is one of CENTRE_UNUSABLE,
    CENTRE_TENSION, MIN_RADIUS; ``domain`` the (too small) domain, for a MIN_RADIUS refusal of a computed or
    cached domain, else None (the plant's disc check failed before any continuation)."""

    def __init__(self, cause: str, why: str, domain=None) -> None:
        # the plant's own refusal ("no usable domain near the centre: ...") is said in its words
        super().__init__(why if why.startswith("no usable domain") else f"no usable domain: {why}")
        self.cause = cause
        self.domain = domain


class DomainTimeBudgetExceeded(DomainUnavailableError, RuntimeError):
    """The computation ran past its time budget and was stopped between two stages (nothing stored)."""


__all__ = ["CENTRE_TENSION", "CENTRE_UNUSABLE", "DomainTimeBudgetExceeded", "DomainUnavailableError", "MIN_RADIUS",
           "MIN_RADIUS_FRACTION", "NoUsableDomainError"]
