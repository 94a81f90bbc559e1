"""The bench runs through bifpy's own Python API (``bifpy.auto.run`` / ``bifpy.auto.restart``).

This is AUTO-07p the way a Python user of the PyPI package ``bifpy`` drives it: the model is the
*same Python code* our engine calls (``models.py``: ``f(x, p)`` and the one-pass ``(f, f_x, f_p)``
passed as bifpy's ``jac`` callback, ``JAC = 1``), AUTO-07p's Fortran engine calls it back through
ctypes, and every call runs in bifpy's own worker subprocess (its start is part of the call, as
it is for every bifpy user). The constants are those of ``bench/auto/c.*`` (tolerances 1e-10,
``DS``/``DSMAX``, ``UZR``/``UZSTOP``/``STOP``); the native runs of ``autorun.py`` link a
*Fortran* version of the model instead (``bench/auto/*.f90``), i.e. bifpy's ``transpile=True``
route without its per-call compile.

Every function returns ``(wall seconds of the bifpy call, number of continuation points, result)``.
"""

from __future__ import annotations

import math
import time

import numpy as np

import models

_RAD2DEG = 180.0 / math.pi
_ANGLES = [30.0, 60.0, 90.0, 120.0, 150.0, -30.0, -60.0, -90.0, -120.0, -150.0]


class BifpyUnavailable(RuntimeError):
    """bifpy missing: run `bash bench/setup_auto.sh`."""


def _auto():
    try:
        from bifpy import auto
    except Exception as exc:  # pragma: no cover - environment dependent
        raise BifpyUnavailable(f"bifpy is not importable ({exc!r}); run `bash bench/setup_auto.sh`") from exc
    return auto


def callbacks(m: models.Model, icu: list[int]):
    """bifpy's ``func``, ``jac`` (``(f_x, f_p[:, icu])``) and ``stpnt`` for model ``m``; ``p`` is
    ``PAR(1..len(m.p0))`` (models.py uses AUTO's PAR order)."""
    npar = m.p0.size
    cols = [i - 1 for i in icu]
    cdpr = m.name.startswith("cdpr")

    def func(u, par):
        return m.f(u, par[:npar])

    model_cols = [c for c in cols if c < npar]      # PAR(11) (a period) is not the model's: zero column
    slots = [k for k, c in enumerate(cols) if c < npar]

    def widen(fp):
        if len(model_cols) == len(cols):
            return fp
        out = np.zeros((fp.shape[0], len(cols)))
        out[:, slots] = fp
        return out

    if cdpr:        # the CDPR model computes only the parameter columns asked for (as our engine asks)
        def jac(u, par):
            _, fx, fp = m.fjac(u, par[:npar], free=model_cols)
            return fx, widen(fp)
    else:
        def jac(u, par):
            _, fx, fp = m.fjac(u, par[:npar])
            return fx, widen(fp[:, model_cols])

    def stpnt(u, par, t):
        u[:] = m.x0
        par[:npar] = m.p0

    return func, jac, stpnt


def _angle_pvls(u, par, extras):
    """PAR(12) = atan2(y_r, x_r) in degrees (bench/auto/cdpr.f90's PVLS)."""
    par[11] = math.atan2(par[1], par[0]) * _RAD2DEG


def settings(ndim: int, nmx: int, ds: float, dsmax: float, rl0: float, rl1: float, isw: int = 1, **extra) -> dict:
    """The constants of bench/auto/c.* (EPSL = EPSU = 1e-10, JAC = 1, IADS = 1, ...)."""
    auto = _auto()
    s = dict(ips=auto.IPS_EQUILIBRIUM, ndim=ndim, npar=12, nmx=nmx, ntst=20, ncol=4, iad=3, ilp=1, isp=1,
             isw=isw, iads=1, itmx=8, itnw=7, nwtn=3, jac=1, ds=ds, dsmin=1e-6, dsmax=dsmax, rl0=rl0, rl1=rl1,
             a0=0.0, a1=100.0, epsl=1e-10, epsu=1e-10, epss=1e-8, npr=100000, mxbf=0)
    s.update(extra)
    return s


def _points(res) -> int:
    return sum(len(b.points) for b in res.branches)


def equilibrium_run(m: models.Model, settings_: dict, icu=(1,), stop=None):
    """One ``bifpy.auto.run`` of the equilibria of ``m``."""
    auto = _auto()
    func, jac, stpnt = callbacks(m, list(icu))
    t0 = time.perf_counter()
    res = auto.run(func, stpnt, settings_, icu=list(icu), jac=jac, stop=stop)
    return time.perf_counter() - t0, _points(res), res


def brusselator_300(nmx: int = 300):
    """bench/auto/c.bru with NMX = nmx, RL1 = 1e9 (bench_engine's 300-point run)."""
    return equilibrium_run(models.brusselator(), settings(2, nmx, 0.01, 0.05, 0.0, 1e9))


def cdpr_ray_300(kind: str = "pid", nmx: int = 300):
    """bench/auto/c.cdpr_<kind> with NMX = nmx, no STOP, DSMAX = 0.002, RL1 = 1e9."""
    m = models.cdpr(kind)
    return equilibrium_run(m, settings(m.x0.size, nmx, 0.002, 0.002, -0.1, 1e9))


def first_special(res, kind: str):
    """The first labelled point of AUTO type ``kind`` (``'HB'`` or ``'LP'``) of a bifpy result."""
    from bifpy.results import PointType

    want = {"HB": PointType.HOPF_BIFURCATION, "LP": PointType.FOLD}[kind]
    for b in res.branches:
        for pt in b.points:
            if pt.is_labeled and pt.point_type == want:
                return pt
    raise RuntimeError(f"no {kind} point in the bifpy run")


def cdpr_start(kind: str):
    """Run 1 of bench/auto/c.cdpr_<kind>: from the centre along +x to the first HB (PID) / LP (PD)."""
    m = models.cdpr(kind)
    label = "HB" if kind == "pid" else "LP"
    _, _, res = equilibrium_run(m, settings(m.x0.size, 400, 0.002, 0.01, -0.1, 0.3), stop=[f"{label}1"])
    return m, first_special(res, label)


def cdpr_closed_curve(m: models.Model, start, dsmax: float):
    """Runs 2 + 3 of bench/auto/c.cdpr_<kind> (ISW = 2 in (x_r, y_r) from ``start``, the two halves
    up to y_r = 0 on the -x side, UZR on the 30-degree rays) at DSMAX = ``dsmax``; the time and
    points of both restarts together."""
    auto = _auto()
    func, jac, stpnt = callbacks(m, [1, 2])
    wall, pts = 0.0, 0
    results = []
    for ds in (0.002, -0.002):
        s = settings(m.x0.size, 2000, ds, dsmax, -1.0, 1.0, isw=2)
        t0 = time.perf_counter()
        res = auto.restart(func, s, start, icu=[1, 2], isw=2, jac=jac, pvls=_angle_pvls,
                           uzr={12: _ANGLES}, uzstop={2: 0.0})
        wall += time.perf_counter() - t0
        pts += _points(res)
        results.append(res)
    return wall, pts, results


def end_point(results) -> np.ndarray:
    """(x_r, y_r) of the last point of each half (they meet on the -x axis)."""
    return np.array([[r.branches[-1].points[-1].parameters[0], r.branches[-1].points[-1].parameters[1]]
                     for r in results])


def brusselator_hopf():
    """Run 1 of bench/auto/c.bru up to its HB (the restart point of the cycles)."""
    _, _, res = equilibrium_run(models.brusselator(), settings(2, 300, 0.01, 0.05, 0.0, 3.0), stop=["HB1"])
    return first_special(res, "HB")


def brusselator_cycles(hb, ntst: int = 40):
    """bench/auto/c.bru.2 through bifpy: periodic orbits from ``hb`` (IPS = 2, ICP = b, PAR(11)), UZR at
    b = 2.5, 3, to b = 3.05."""
    auto = _auto()
    m = models.brusselator()
    func, jac, _ = callbacks(m, [1, 11])
    s = settings(2, 300, 0.01, 0.1, 0.0, 3.05, ips=auto.IPS_PERIODIC_ORBIT, ntst=ntst, isp=2, npar=11)
    t0 = time.perf_counter()
    res = auto.restart(func, s, hb, icu=[1, 11], isw=1, jac=jac, uzr={1: [2.5, 3.0]}, source_ips=auto.IPS_EQUILIBRIUM)
    return time.perf_counter() - t0, _points(res), res
