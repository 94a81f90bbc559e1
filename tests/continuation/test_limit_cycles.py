"""Limit cycles from Hopf points by orthogonal collocation, against analytic cycles and a simulation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_stability.continuation import (Branch, ContinuationProblem, ContinuationSettings, ProblemDefinitionError,
                                         continue_equilibrium, continue_limit_cycles,
                                         continue_limit_cycles_from_orbit)
from cdpr_stability.continuation.limit_cycles import collocation_matrices, cycle_mesh, cycle_profile, cycle_values

from models import brusselator, hopf_nf


def _hopf(pb, lo, hi):
    return continue_equilibrium(pb, settings=ContinuationSettings(bounds={pb.param_names[0]: (lo, hi)},
                                                                  max_points=400)).special("H")[0]


def test_collocation_matrices_interpolate_and_differentiate_polynomials_exactly():
    for ncol in (1, 3, 4, 6):
        L, D, w = collocation_matrices(ncol)
        s = np.linspace(0, 1, ncol + 1)
        g, wg = np.polynomial.legendre.leggauss(ncol)
        c = 0.5 * (g + 1)
        poly = np.polynomial.Polynomial(np.arange(1.0, ncol + 2))        # degree ncol
        assert L @ poly(s) == pytest.approx(poly(c), rel=1e-12)
        assert D @ poly(s) == pytest.approx(poly.deriv()(c), rel=1e-10)
        assert w.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("s, omega", [(-1.0, 1.0), (1.0, 2.0)])
def test_hopf_normal_form_cycles(s, omega):
    """r' = mu r + s r^3, theta' = omega: cycles r = sqrt(-mu/s), T = 2 pi/omega, on the side mu s < 0;
    nontrivial Floquet multiplier exp(-2 mu T) (stable iff supercritical, s < 0)."""
    pb = ContinuationProblem(hopf_nf(s, omega), [0.0, 0.0], [-0.5], ["mu"], free="mu")
    lc = continue_limit_cycles(pb, _hopf(pb, -1, 1), settings=ContinuationSettings(max_points=40,
                                                                                   bounds={"mu": (-0.5, 0.5)}))
    assert lc.kind == "LC" and len(lc) == 40
    mu = lc.param("mu")
    assert np.all(mu * s < 0) and abs(mu[-1]) > 0.05                      # away from the Hopf point, on its side
    amp = np.array([pt.data["amplitude"] for pt in lc])
    period = np.array([pt.data["period"] for pt in lc])
    assert amp == pytest.approx(np.sqrt(-mu / s), abs=1e-8)          # max over the collocation polynomial
    assert period == pytest.approx(2 * math.pi / omega, abs=1e-9)
    for pt in lc.points[1:]:
        nontrivial = max(pt.eigenvalues, key=lambda m: abs(abs(m) - 1.0))
        assert abs(nontrivial) == pytest.approx(math.exp(-2 * pt.p[0] * pt.data["period"]), rel=1e-8)
        # every node on the circle (to the collocation error of a degree-4 piece over 1/20 of a turn)
        assert np.linalg.norm(cycle_profile(pt), axis=1) == pytest.approx(pt.data["amplitude"], abs=1e-7)
    assert set(lc.n_unstable.tolist()) == ({0} if s < 0 else {1})


def _quintic(u, p):                    # r' = mu r + r^3 - r^5, theta' = 1
    x, y = u
    r2 = x * x + y * y
    g = p[0] + r2 - r2 * r2
    return np.array([g * x - y, x + g * y])


def test_fold_of_cycles_is_located_where_the_cycle_changes_stability():
    """Cycles mu = r^4 - r^2 from the subcritical Hopf at mu = 0: LPC at r^2 = 1/2, mu = -1/4; unstable
    below it (small cycles), stable above (multiplier exp(2 r^2 (1 - 2 r^2) T))."""
    pb = ContinuationProblem(_quintic, [0.0, 0.0], [-0.5], ["mu"], free="mu")
    h = _hopf(pb, -1, 1)
    assert h.data["l1"] > 0
    lc = continue_limit_cycles(pb, h, settings=ContinuationSettings(max_points=300, max_step=0.2,
                                                                    bounds={"mu": (-0.5, 0.5)}))
    (lpc,) = lc.special("LPC")
    assert lpc.p[0] == pytest.approx(-0.25, abs=1e-9)
    assert lpc.data["amplitude"] == pytest.approx(math.sqrt(0.5), abs=1e-6)
    assert lpc.data["period"] == pytest.approx(2 * math.pi, abs=1e-9)
    amp = np.array([pt.data["amplitude"] for pt in lc])
    assert lc.param("mu") == pytest.approx(amp ** 4 - amp ** 2, abs=1e-7)
    small, large = amp < math.sqrt(0.5) - 0.01, amp > math.sqrt(0.5) + 0.01
    assert small.any() and large.any()
    assert set(lc.n_unstable[small].tolist()) == {1} and set(lc.n_unstable[large].tolist()) == {0}


def test_brusselator_cycle_matches_a_simulation():
    """a = 1, Hopf at b = 2 (supercritical): the continued cycle at b = 2.5 (a UZ point of b - 2.5) has
    the period and the orbit of a long simulation, which it attracts (n_unstable = 0)."""
    pb = ContinuationProblem(lambda u, p: brusselator(u, [p[1], p[0]]), [1.0, 1.5], [1.5, 1.0], ["b", "a"], free="b")
    h = _hopf(pb, 0.5, 3.0)
    assert h.p[0] == pytest.approx(2.0, abs=1e-8)
    st = ContinuationSettings(max_points=300, max_step=0.3, bounds={"b": (1.5, 2.6)},
                              user_functions={"b25": lambda x, p: p[0] - 2.5})
    lc = continue_limit_cycles(pb, h, settings=st)
    (uz,) = lc.special("UZ")
    pt = lc.points[uz.index]
    T = pt.data["period"]
    assert pt.n_unstable == 0
    f = lambda t, u: brusselator(u, [1.0, 2.5])
    sol = solve_ivp(f, (0, 60 * T), [1.0, 2.0], rtol=1e-11, atol=1e-12, dense_output=True)
    # period of the simulated orbit: upward crossings of x = 1 in the last 20 periods
    t = np.linspace(40 * T, 60 * T, 200001)
    x = sol.sol(t)[0] - 1.0
    k = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    assert np.mean(np.diff(tc)) == pytest.approx(T, rel=1e-6)
    # the simulated orbit lies on the computed cycle
    U = cycle_profile(pt)
    orbit = sol.sol(np.linspace(50 * T, 51 * T, 400)).T
    gap = np.min(np.linalg.norm(orbit[:, None, :] - U[None, :, :], axis=2), axis=1)
    spacing = np.max(np.linalg.norm(np.diff(U, axis=0), axis=1))
    assert np.max(gap) < spacing


def test_round_trip_and_bad_start(tmp_path):
    pb = ContinuationProblem(hopf_nf(-1.0), [0.0, 0.0], [-0.5], ["mu"], free="mu")
    h = _hopf(pb, -1, 1)
    lc = continue_limit_cycles(pb, h, settings=ContinuationSettings(max_points=10), ntst=10, ncol=3)
    back = Branch.from_json(lc.to_json())
    assert back.kind == "LC" and np.allclose(cycle_profile(back.points[-1]), cycle_profile(lc.points[-1]))
    with pytest.raises(ProblemDefinitionError, match="omega"):
        continue_limit_cycles(pb, lc.points[0])          # not a Hopf point


def _twisted(kind, kappa=0.3):
    """The unit circle of the (X, Y) plane is a cycle of period 2 pi for every mu, with normal
    coordinates (rho, z) = (R - 1, Z) obeying linear dynamics in a frame that turns with the cycle:
    'PD': (rho, z) = Rot(theta/2) (a, b), a' = mu a, b' = -b, so after one turn the frame is flipped:
          multipliers -exp(2 pi mu), -exp(-2 pi) (PD at mu = 0);
    'NS': rho' = mu rho - kappa z, z' = kappa rho + mu z: exp(2 pi mu) exp(+-2 pi i kappa) (NS at mu = 0);
    'saddle': rho' = (mu + 1) rho, z' = (mu - 1) z: real exp(2 pi (mu +- 1)), product 1 at mu = 0
          (a neutral saddle cycle: the NS test function vanishes, but it is no NS point)."""
    def f(u, p):
        X, Y, Z = u
        mu = p[0]
        R = np.sqrt(X * X + Y * Y)
        c, s = X / R, Y / R
        rho, z = R - 1.0, Z
        if kind == "PD":
            a, b = 0.5 * (mu - 1.0), 0.5 * (mu + 1.0)      # Rot(th/2) diag(mu, -1) Rot(-th/2) = a I + b [[c, s], [s, -c]]
            drho = -0.5 * z + a * rho + b * (c * rho + s * z)
            dz = 0.5 * rho + a * z + b * (s * rho - c * z)
        elif kind == "NS":
            drho, dz = mu * rho - kappa * z, kappa * rho + mu * z
        else:
            drho, dz = (mu + 1.0) * rho, (mu - 1.0) * z
        return np.array([drho * c - Y, drho * s + X, dz])
    return f


def _circle(tau):
    return np.column_stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau), 0.0 * tau])


def _from_circle(kind):
    pb = ContinuationProblem(_twisted(kind), [1.0, 0.0, 0.0], [-0.5], ["mu"], free="mu")
    return continue_limit_cycles_from_orbit(pb, _circle, 2 * np.pi, [-0.5], settings=ContinuationSettings(
        max_points=100, max_step=0.1, bounds={"mu": (-0.5, 0.5)}))


def _nontrivial(pt):
    m = pt.eigenvalues
    return np.delete(m, int(np.argmin(np.abs(m - 1.0))))


def test_period_doubling_is_located_at_the_multiplier_minus_one():
    lc = _from_circle("PD")
    (pd,) = lc.special("PD")
    assert abs(pd.p[0]) < 1e-9 and pd.data["multiplier"] == pytest.approx(-1.0, abs=1e-9)
    assert pd.data["period"] == pytest.approx(2 * np.pi, abs=1e-9)
    for pt in lc.points:
        expected = sorted([-math.exp(2 * np.pi * pt.p[0]), -math.exp(-2 * np.pi)])
        assert sorted(_nontrivial(pt).real) == pytest.approx(expected, abs=1e-8)
        assert pt.n_unstable == (1 if pt.p[0] > 1e-9 else 0) or abs(pt.p[0]) < 1e-9
    assert not lc.special("NS") and not lc.special("LPC")


def test_neimark_sacker_is_located_with_its_rotation_angle():
    lc = _from_circle("NS")
    (ns,) = lc.special("NS")
    assert abs(ns.p[0]) < 1e-9 and ns.data["theta"] == pytest.approx(2 * np.pi * 0.3, abs=1e-8)
    for pt in lc.points:
        pair = _nontrivial(pt)
        assert sorted(pair.imag) == pytest.approx(sorted(np.exp(2 * np.pi * pt.p[0]) * np.sin([-0.6 * np.pi, 0.6 * np.pi])),
                                                  abs=1e-8)
        assert pt.n_unstable == (2 if pt.p[0] > 1e-9 else 0) or abs(pt.p[0]) < 1e-9
    assert not lc.special("PD")


def test_a_neutral_saddle_cycle_is_not_neimark_sacker():
    lc = _from_circle("saddle")
    assert lc.termination.value == "parameter_bound"
    assert not lc.special("NS") and not lc.special("PD")
    assert set(lc.n_unstable.tolist()) == {1}          # exp(2 pi (mu + 1)) > 1 throughout


def test_orbit_samples_as_a_start_and_their_validation():
    pb = ContinuationProblem(_twisted("NS"), [1.0, 0.0, 0.0], [-0.5], ["mu"], free="mu")
    samples = _circle(np.linspace(0, 1, 50))
    lc = continue_limit_cycles_from_orbit(pb, samples, 2 * np.pi, [-0.5], settings=ContinuationSettings(
        max_points=5, backward=True))
    assert np.all(np.diff(lc.param("mu")) < 0)                       # backward: decreasing mu
    with pytest.raises(ProblemDefinitionError, match="shape"):
        continue_limit_cycles_from_orbit(pb, samples[:, :2], 2 * np.pi, [-0.5])
    with pytest.raises(ProblemDefinitionError, match="period"):
        continue_limit_cycles_from_orbit(pb, samples, -1.0, [-0.5])


def _simulated_period(b):
    f = lambda t, u: brusselator(u, [1.0, b])
    crossing = lambda t, u: u[0] - 1.0
    crossing.direction = 1
    sol = solve_ivp(f, (0.0, 600.0), [1.0, 2.0], rtol=1e-13, atol=1e-13, events=crossing, method="DOP853")
    return float(np.mean(np.diff(sol.t_events[0][-20:])))


def test_mesh_adaptation_follows_the_cycle_and_gains_two_digits():
    """Brusselator (a = 1) at b = 3, a relaxation-like cycle: with ntst = 20 the uniform mesh's period
    is ~4e-6 off a long simulation's, the adapted one (every 3 points) < 1e-7 off; its intervals
    differ in width by more than 2x, and the stored profile is the collocation polynomial's nodes."""
    pb = ContinuationProblem(lambda u, p: brusselator(u, [p[1], p[0]]), [1.0, 1.5], [1.5, 1.0], ["b", "a"], free="b")
    h = _hopf(pb, 0.5, 3.0)
    truth = _simulated_period(3.0)
    err = {}
    for adapt in (0, 3):
        st = ContinuationSettings(max_points=300, max_step=0.3, fun_tol=1e-10, var_tol=1e-10, bounds={"b": (1.5, 3.05)},
                                  user_functions={"b3": lambda x, p: p[0] - 3.0})
        lc = continue_limit_cycles(pb, h, settings=st, ntst=20, adapt=adapt)
        pt = lc.points[lc.special("UZ")[0].index]
        err[adapt] = abs(pt.data["period"] - truth)
        mesh = cycle_mesh(pt)
        widths = np.diff(mesh[::4])
        assert (widths.max() / widths.min() > 2.0) == (adapt > 0)
        assert cycle_values(pt, mesh) == pytest.approx(cycle_profile(pt), abs=1e-12)
    assert err[0] > 1e-6 and err[3] < 1e-7


def test_piecewise_interpolation_reproduces_piecewise_polynomials_exactly():
    """On a nonuniform mesh, P U at arbitrary times equals the degree-ncol polynomial of each interval
    through its nodes (a different cubic / quartic per interval, numpy's Polynomial as the reference)."""
    from cdpr_stability.continuation.limit_cycles import interval_points, piecewise_interpolation

    rng = np.random.default_rng(8)
    for ncol in (1, 3, 4):
        b = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, 5)), [1.0]])
        polys = [np.polynomial.Polynomial(rng.standard_normal(ncol + 1)) for _ in range(b.size - 1)]
        nodes = np.append(interval_points(b, ncol), 1.0)
        # node values: interval j's polynomial at its nodes (the shared end node from the next interval,
        # so make the polynomials agree there by shifting each by a constant)
        for j in range(1, len(polys)):
            polys[j] = polys[j] + (polys[j - 1](b[j]) - polys[j](b[j]))
        U = np.array([polys[min(np.searchsorted(b, tk, side="right") - 1, len(polys) - 1)](tk) for tk in nodes])
        times = rng.uniform(0.0, 1.0, 50)
        ref = np.array([polys[min(np.searchsorted(b, tk, side="right") - 1, len(polys) - 1)](tk) for tk in times])
        assert piecewise_interpolation(b, ncol, times) @ U == pytest.approx(ref, rel=1e-11, abs=1e-11)
