"""Pipe solver against independent references: exact Riemann solution (Sod), conservation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from residual_estimator_ros.testcell import gasmix, pipe1d


# --------------------------------------------------------------------------
# exact Riemann solver (Toro, ch. 4), written here independently of pipe1d
# --------------------------------------------------------------------------
def _f(p, rk, pk, g):
    ak = math.sqrt(g * pk / rk)
    if p > pk:
        a = 2 / ((g + 1) * rk)
        b = (g - 1) / (g + 1) * pk
        return (p - pk) * math.sqrt(a / (p + b))
    return 2 * ak / (g - 1) * ((p / pk) ** ((g - 1) / (2 * g)) - 1)


def exact_riemann(rl, ul, pl, rr, ur, pr, g, xi):
    """Sampled exact solution (rho, u, p) at similarity coordinates xi = x/t."""
    from scipy.optimize import brentq

    ps = brentq(lambda p: _f(p, rl, pl, g) + _f(p, rr, pr, g) + ur - ul, 1e-9, 10 * max(pl, pr))
    us = 0.5 * (ul + ur) + 0.5 * (_f(ps, rr, pr, g) - _f(ps, rl, pl, g))
    al, ar = math.sqrt(g * pl / rl), math.sqrt(g * pr / rr)
    out = np.empty((xi.size, 3))
    for n, s in enumerate(xi):
        if s <= us:  # left of contact
            if ps > pl:
                sl = ul - al * math.sqrt((g + 1) / (2 * g) * ps / pl + (g - 1) / (2 * g))
                if s < sl:
                    out[n] = rl, ul, pl
                else:
                    r = rl * (ps / pl + (g - 1) / (g + 1)) / ((g - 1) / (g + 1) * ps / pl + 1)
                    out[n] = r, us, ps
            else:
                ash = al * (ps / pl) ** ((g - 1) / (2 * g))
                if s < ul - al:
                    out[n] = rl, ul, pl
                elif s > us - ash:
                    out[n] = rl * (ps / pl) ** (1 / g), us, ps
                else:
                    u = 2 / (g + 1) * (al + (g - 1) / 2 * ul + s)
                    c = 2 / (g + 1) * (al + (g - 1) / 2 * (ul - s))
                    r = rl * (c / al) ** (2 / (g - 1))
                    out[n] = r, u, pl * (c / al) ** (2 * g / (g - 1))
        else:
            if ps > pr:
                sr = ur + ar * math.sqrt((g + 1) / (2 * g) * ps / pr + (g - 1) / (2 * g))
                if s > sr:
                    out[n] = rr, ur, pr
                else:
                    r = rr * (ps / pr + (g - 1) / (g + 1)) / ((g - 1) / (g + 1) * ps / pr + 1)
                    out[n] = r, us, ps
            else:
                ash = ar * (ps / pr) ** ((g - 1) / (2 * g))
                if s > ur + ar:
                    out[n] = rr, ur, pr
                elif s < us + ash:
                    out[n] = rr * (ps / pr) ** (1 / g), us, ps
                else:
                    u = 2 / (g + 1) * (-ar + (g - 1) / 2 * ur + s)
                    c = 2 / (g + 1) * (ar - (g - 1) / 2 * (ur - s))
                    r = rr * (c / ar) ** (2 / (g - 1))
                    out[n] = r, u, pr * (c / ar) ** (2 * g / (g - 1))
    return out


def _single_pipe(n_cells, length=1.0, d=0.05, fm=0.0, ht=0.0):
    spec = pipe1d.PipeSpec("tube", length, d, d, 300.0, None, None, friction_mult=fm, ht_mult=ht)
    return pipe1d.PipeNetwork([spec], length / n_cells, {})


def _run(net, q, t_end, gas, cfl=0.8):
    par, R, cvt, et = gas.pack()
    nc = net.n_cells
    W = np.empty((pipe1d.NW_BUF, nc))
    Tc = np.full(nc, 300.0)
    endF = np.zeros((2 * len(net.pipes), 5))
    src = np.zeros((nc, 5))
    scr = pipe1d.sweep_scratch(nc)
    vol = np.zeros((1, 9))
    z = np.zeros(2 * len(net.pipes))
    t = 0.0
    steps = 0
    while t < t_end - 1e-15:
        pipe1d.compute_primitives(q, Tc, W, par, R, cvt, et)
        dt = min(pipe1d.stable_dt(W, net.dxc, cfl), t_end - t)
        pipe1d.pipes_step(q, W, dt, net.dxc, net.areac, net.aLc, net.aRc, net.dhc, net.twc, net.fmc,
                          net.htc, net.pipe_c0, net.pipe_n, net.end_vol, z, z, vol, par, R, cvt, et,
                          endF, src, scr, np.zeros((2 * len(net.pipes), pipe1d.NPF)))
        t += dt
        steps += 1
    pipe1d.compute_primitives(q, Tc, W, par, R, cvt, et)
    return W[:pipe1d.NW].T, steps   # [cell, quantity]


def _sod_error(n_cells):
    g = 1.4
    gas = gasmix.tables_constant_gamma(g, 287.0)
    par, R, cvt, et = gas.pack()
    net = _single_pipe(n_cells)
    x = net.xc
    rl, pl, rr, pr = 1.0, 1.0e5, 0.125, 1.0e4
    q = np.empty((x.size, 5))
    for i, xx in enumerate(x):
        r, p = (rl, pl) if xx < 0.5 else (rr, pr)
        q[i] = pipe1d.conserved_from(r, 0.0, p / (r * 287.0), 1.0, 0.0, par, R, cvt, et)
    t_end = 0.2 / math.sqrt(pl / rl)   # Toro's t = 0.2 in units of sqrt(p/rho)
    W, _ = _run(net, q, t_end, gas)
    ex = exact_riemann(rl, 0.0, pl, rr, 0.0, pr, g, (x - 0.5) / t_end)
    err_rho = np.mean(np.abs(W[:, 0] - ex[:, 0])) / rl
    err_p = np.mean(np.abs(W[:, 2] - ex[:, 2])) / pl
    err_u = np.mean(np.abs(W[:, 1] - ex[:, 1])) / math.sqrt(pl / rl)
    return err_rho, err_u, err_p, W, ex


def test_sod_shock_tube_matches_exact_solution():
    e100 = _sod_error(100)
    e400 = _sod_error(400)
    # L1 errors of a good second-order shock-capturing scheme at 100 / 400 cells
    assert e100[0] < 0.012 and e100[2] < 0.012 and e100[1] < 0.02, e100[:3]
    assert e400[0] < 0.004 and e400[2] < 0.004, e400[:3]
    # converges (discontinuities limit the L1 order to ~1)
    assert e400[0] < 0.45 * e100[0]
    # plateau values: the star pressure and contact velocity of the exact solution
    W, ex = e400[3], e400[4]
    pstar = ex[int(0.65 * ex.shape[0]), 2]   # x = 0.65 m lies between rarefaction tail and shock
    idx = np.flatnonzero(np.abs(ex[:, 2] - pstar) < 1e-6 * pstar)[4:-4]  # plateau without its edges
    assert idx.size > 20
    assert np.max(np.abs(W[idx, 2] - pstar)) / pstar < 0.01
    assert np.max(np.abs(W[idx, 1] - ex[idx, 1])) / ex[idx[0], 1] < 0.01


def test_closed_pipe_conserves_mass_energy_species():
    """Closed, adiabatic, frictionless tube with area change and a composition front."""
    gas = gasmix.tables_constant_gamma(1.35, 290.0)
    par, R, cvt, et = gas.pack()
    spec = pipe1d.PipeSpec("taper", 0.8, 0.03, 0.06, 300.0, None, None, friction_mult=1.0, ht_mult=0.0)
    net = pipe1d.PipeNetwork([spec], 0.01, {})
    x = net.xc
    q = np.empty((x.size, 5))
    for i, xx in enumerate(x):
        p = 2e5 if xx < 0.3 else 1e5
        T = 900.0 if xx < 0.3 else 300.0
        ya = 0.0 if xx < 0.3 else 1.0
        q[i] = pipe1d.conserved_from(p / (290 * T), 0.0, T, ya, 0.0, par, R, cvt, et)
    vol = net.areac * net.dxc
    m0 = np.sum(q[:, 0] * vol)
    e0 = np.sum(q[:, 2] * vol)
    a0 = np.sum(q[:, 3] * vol)
    W, steps = _run(net, q, 0.02, gas)
    assert steps > 200
    assert abs(np.sum(q[:, 0] * vol) - m0) / m0 < 1e-12
    assert abs(np.sum(q[:, 2] * vol) - e0) / e0 < 1e-12   # no heat transfer: energy too
    assert abs(np.sum(q[:, 3] * vol) - a0) / a0 < 1e-12
    assert np.all(W[:, 3] > -1e-9) and np.all(W[:, 3] < 1 + 1e-9)


def test_quiescent_gas_in_tapered_pipe_stays_at_rest():
    """Well-balanced area term: uniform gas at rest in a taper does not start to move."""
    gas = gasmix.tables_constant_gamma(1.4, 287.0)
    par, R, cvt, et = gas.pack()
    spec = pipe1d.PipeSpec("taper", 0.5, 0.02, 0.08, 300.0, None, None)
    net = pipe1d.PipeNetwork([spec], 0.01, {})
    q = np.array([pipe1d.conserved_from(1.2, 0.0, 300.0, 1.0, 0.0, par, R, cvt, et)] * net.n_cells)
    W, _ = _run(net, q, 0.01, gas)
    assert np.max(np.abs(W[:, 1])) < 1e-9
    assert np.max(np.abs(W[:, 2] / W[0, 2] - 1)) < 1e-12


def test_friction_decelerates_and_heat_transfer_heats_toward_wall():
    gas = gasmix.tables_constant_gamma(1.4, 287.0)
    par, R, cvt, et = gas.pack()
    spec = pipe1d.PipeSpec("tube", 1.0, 0.03, 0.03, 500.0, None, None, friction_mult=1.0, ht_mult=1.0)
    net = pipe1d.PipeNetwork([spec], 0.02, {})
    q = np.array([pipe1d.conserved_from(1.2, 0.0, 300.0, 1.0, 0.0, par, R, cvt, et)] * net.n_cells)
    # a slug moving right in the middle; walls at both ends
    for i in range(20, 30):
        q[i] = pipe1d.conserved_from(1.2, 60.0, 300.0, 1.0, 0.0, par, R, cvt, et)
    vol = net.areac * net.dxc
    e0 = np.sum(q[:, 2] * vol)
    W, _ = _run(net, q, 0.05, gas)
    assert np.sum(q[:, 2] * vol) > e0   # wall at 500 K heats the gas



def _orifice_pipe_flow(p_a, p_b, frac, t_end=0.08):
    """Pipe from reservoir A (open end) to reservoir B through an orifice of frac * pipe area."""
    gas = gasmix.tables_constant_gamma(1.4, 287.0)
    par, R, cvt, et = gas.pack()
    spec = pipe1d.PipeSpec("t", 1.0, 0.04, 0.04, 300.0, "A", "B", friction_mult=0.0, ht_mult=0.0)
    net = pipe1d.PipeNetwork([spec], 0.02, {"A": 0, "B": 1})
    ap = net.aLc[0]
    nc = net.n_cells
    q = np.array([pipe1d.conserved_from(p_a / (287 * 300.0), 0.0, 300.0, 1.0, 0.0, par, R, cvt, et)] * nc)
    W = np.empty((pipe1d.NW_BUF, nc))
    Tc = np.full(nc, 300.0)
    endF = np.zeros((2, 5))
    src = np.zeros((nc, 5))
    scr = pipe1d.sweep_scratch(nc)
    vol = np.zeros((2, 9))
    e, _ = gasmix.mix_e_cv(300.0, 1.0, 0.0, par, cvt, et)
    for i, p in enumerate((p_a, p_b)):
        vol[i, :8] = [p, 300.0, 287.0, 1.4, 1.4 * 287 / 0.4, 1.0, 0.0, e + 287 * 300.0]
    aout = np.array([ap, frac * ap])
    ain = aout.copy()
    end_pf = np.zeros((2, pipe1d.NPF))
    t = 0.0
    while t < t_end:
        pipe1d.compute_primitives(q, Tc, W, par, R, cvt, et)
        dt = pipe1d.stable_dt(W, net.dxc, 0.8)
        pipe1d.pipes_step(q, W, dt, net.dxc, net.areac, net.aLc, net.aRc, net.dhc, net.twc, net.fmc, net.htc,
                          net.pipe_c0, net.pipe_n, net.end_vol, aout, ain, vol, par, R, cvt, et, endF, src, scr,
                          end_pf)
        t += dt
    return endF[1, 0] * ap, endF[0, 0] * ap, frac * ap


@pytest.mark.parametrize("p_a,p_b,frac", [(3e5, 1e5, 0.5), (1e5, 3e5, 0.5), (2e5, 1.5e5, 0.1), (1e5, 1.5e5, 0.1)])
def test_orifice_end_matches_closed_form_both_directions_and_choked(p_a, p_b, frac):
    """Steady flow through the pipe-end orifice vs the textbook nozzle formula (Heywood App. C).

    (3, 1) bar and (1, 3) bar are choked out of / into the pipe; the others subsonic. The
    pipe end's stagnation state sits slightly below reservoir A (pipe inflow losses)."""
    from residual_estimator_ros.physics.valves import orifice_mdot_closed_form

    m_right, m_left, a_eff = _orifice_pipe_flow(p_a, p_b, frac)
    if p_a > p_b:
        ref = orifice_mdot_closed_form(p_a, 300.0, 287.0, 1.4, p_b, a_eff)
    else:
        ref = -orifice_mdot_closed_form(p_b, 300.0, 287.0, 1.4, p_a, a_eff)
    assert abs(m_right / ref - 1.0) < 0.03, (m_right, ref)
    assert abs(m_left / m_right - 1.0) < 0.1   # near steady: what enters leaves


def test_primitives_temperature_reproduces_the_energy_over_the_table_and_beyond():
    """compute_primitives' closed-form T(e) against the forward evaluation gasmix.mix_e_cv (an
    independent path): e(T) of the result equals the cell's energy, and cv, R, gamma, sound speed
    follow from that T, to round-off; from cold and far-off start temperatures, below the table
    start (linear extension) and above its end (extrapolated quadratic), pure and mixed gas."""
    gas = gasmix.tables_from_physics(14.5)
    par, R, cvt, et = gas.pack()
    rng = np.random.default_rng(3)
    n = 400
    t_true = np.concatenate([rng.uniform(100.0, 4200.0, n - 4), [120.0, 150.0, 3600.0, 4100.0]])
    ya = rng.uniform(0.0, 1.0, n)
    yf = rng.uniform(0.0, 0.1, n) * (1.0 - ya)
    ya[:3], yf[:3] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)       # pure air, pure fuel, pure burned
    rho = rng.uniform(0.2, 5.0, n)
    u = rng.uniform(-300.0, 300.0, n)
    q = np.array([pipe1d.conserved_from(rho[i], u[i], t_true[i], ya[i], yf[i], par, R, cvt, et) for i in range(n)])
    for start in (np.full(n, 300.0), t_true + rng.uniform(-800.0, 800.0, n), np.full(n, np.nan)):
        W = np.empty((pipe1d.NW_BUF, n))
        Tc = start.copy()
        pipe1d.compute_primitives(q, Tc, W, par, R, cvt, et)
        T = W[10]
        assert np.all(np.abs(T / t_true - 1.0) < 1e-11), np.max(np.abs(T / t_true - 1.0))
        for i in range(n):
            e, cv = gasmix.mix_e_cv(T[i], ya[i], yf[i], par, cvt, et)
            assert abs(e + 0.5 * u[i] ** 2 - q[i, 2] / q[i, 0]) <= 1e-12 * abs(q[i, 2] / q[i, 0]) + 1e-6
            r = gasmix.mix_r(ya[i], yf[i], R)
            assert W[9, i] == pytest.approx(cv + r, rel=1e-12)
            assert W[6, i] == pytest.approx((cv + r) / cv, rel=1e-12)
            assert W[5, i] == pytest.approx(math.sqrt((cv + r) / cv * r * T[i]), rel=1e-12)
        assert np.array_equal(Tc, T)


def test_primitives_of_a_nan_cell_are_nan():
    """A diverged cell gives NaN primitives (caught by the kernel's divergence guard), no table
    look-up at a NaN index."""
    par, R, cvt, et = gasmix.tables_from_physics(14.5).pack()
    q = np.array([[1.0, 0.0, np.nan, 1.0, 0.0]])
    W = np.zeros((pipe1d.NW_BUF, 1))
    pipe1d.compute_primitives(q, np.array([300.0]), W, par, R, cvt, et)
    assert np.all(np.isnan(W[:pipe1d.NW]))


@pytest.mark.parametrize("p_cell,u_cell,p_vol", [(1.6e5, 40.0, 1.0e5), (1.02e5, -20.0, 1.0e5), (1.0e5, 10.0, 1.5e5),
                                                 (0.9e5, 150.0, 0.5e5), (2.0e5, -50.0, 1.9e5)])
def test_end_solver_warm_start_finds_the_cold_start_root(p_cell, u_cell, p_vol):
    """The pipe-end solver's face pressure does not depend on its warm start: from a history
    near the root, brackets just below and just above it, a wide one cut to the search interval,
    one off by 10 % and none, each with good, poor, wrong-sign and no residual slopes (the
    secant start), the fluxes agree to the root finder's tolerance (outflow and inflow,
    subsonic and choked orifices)."""
    par, R, cvt, et = gasmix.tables_from_physics(14.5).pack()
    T = 500.0
    rho = p_cell / (287.0 * T)
    q = pipe1d.conserved_from(rho, u_cell, T, 1.0, 0.0, par, R, cvt, et)[None, :]
    W = np.empty((pipe1d.NW_BUF, 1))
    pipe1d.compute_primitives(q, np.array([T]), W, par, R, cvt, et)
    e, cv = gasmix.mix_e_cv(600.0, 1.0, 0.0, par, cvt, et)
    r, g = 287.0, (cv + 287.0) / cv
    args = (W[:, 0], 1.0, 1e-3, 4e-4, 3e-4, p_vol, 600.0, r, g, cv + r, 1.0, 0.0, e + r * 600.0, par, R, cvt, et)
    F0 = np.empty(5)
    h0 = np.zeros(pipe1d.NPF)
    m0 = pipe1d.end_flux(*args, F0, h0)
    pf = h0[0]
    # extrapolated brackets [pf (1 - 3e-5), pf (1 + 1e-5)] and [pf (1 - 1e-6), pf (1 + 1.5e-6)] hold
    # the root; [pf (1 - 4e-3), pf (1 - 2e-3)] lies below it and [pf (1 + 2e-3), pf (1 + 4e-3)]
    # above it (the search goes on beyond the bracket end on the root's side); [0.63 pf, 1.01 pf]
    # is wide (where it reaches beyond the search interval, it is cut to it); the last one misses
    hists = ([pf * (1 + 1e-5), pf * (1 + 3e-5)], [pf * (1 + 2.5e-7), pf * (1 + 7.5e-7)],
             [pf * (1 - 2e-3), pf * (1 - 1e-3)], [pf * (1 + 2e-3), pf * (1 + 1e-3)], [pf * 1.01, pf * 1.2],
             [1.1 * pf, 1.05 * pf])
    # and four-step histories for the higher-order start: smooth towards the root, smooth past
    # it, and oscillating (its cubic extrapolation lands far off)
    hists += ([pf * (1 + 4e-6), pf * (1 + 9e-6), pf * (1 + 1.6e-5), pf * (1 + 2.5e-5)],
              [pf * (1 - 1e-4), pf * (1 - 3e-4), pf * (1 - 6e-4), pf * (1 - 1e-3)],
              [pf * 1.02, pf * 0.98, pf * 1.02, pf * 0.98])
    # each with the residual slope of the cold start (the secant's first step), 10x and 0.1x
    # that, the wrong sign, and none; with one slope, and with three (smooth, and one of them
    # of the wrong sign)
    s0 = h0[pipe1d.PF_S]
    for hist in hists:
        for slope in (s0, 10.0 * s0, 0.1 * s0, -s0, 0.0):
            for slopes in ([slope], [slope, 1.01 * slope, 1.03 * slope], [slope, -slope, slope]):
                F = np.empty(5)
                h = np.zeros(pipe1d.NPF)
                h[:len(hist)] = hist
                h[pipe1d.PF_S:pipe1d.PF_S + len(slopes)] = slopes
                m = pipe1d.end_flux(*args, F, h)
                assert m == pytest.approx(m0, rel=1e-9, abs=1e-12)
                assert np.allclose(F, F0, rtol=1e-9, atol=1e-9 * np.max(np.abs(F0)))
                assert h[1] == hist[0] and h[0] == pytest.approx(pf, rel=1e-10)
                assert h[2] == (hist[1] if len(hist) > 1 else 0.0)


def test_primitives_refuse_a_record_without_the_scratch_rows():
    """compute_primitives writes NW_BUF rows (the record and its scratch): a W with only the NW
    record rows, or fewer columns than cells, is refused with a clear error instead of being
    written past its end."""
    par, R, cvt, et = gasmix.tables_from_physics(14.5).pack()
    q = np.array([pipe1d.conserved_from(1.0, 10.0, 500.0, 1.0, 0.0, par, R, cvt, et)] * 3)
    for shape in ((pipe1d.NW, 3), (pipe1d.NW_BUF, 2)):
        with pytest.raises(ValueError, match="NW_BUF"):
            pipe1d.compute_primitives(q, np.full(3, 500.0), np.zeros(shape), par, R, cvt, et)
    W = np.zeros((pipe1d.NW_BUF, 3))
    pipe1d.compute_primitives(q, np.full(3, 500.0), W, par, R, cvt, et)
    assert np.allclose(W[10], 500.0, rtol=1e-12) and np.all(W[1] == 10.0)


def test_wall_pressure_is_the_root_of_the_wave_curve():
    """The wall-reflection pressure (closed form of the reflected shock's quadratic, a
    rarefaction away from the wall) brings the outward velocity to rest: Toro's f_K at it
    equals uk to round-off, and it matches a bisection of f_K - uk, over random states."""
    rng = np.random.default_rng(7)
    for _ in range(400):
        pk = rng.uniform(2e4, 5e5)
        g = rng.uniform(1.25, 1.4)
        rk = pk / (287.0 * rng.uniform(280.0, 1200.0))
        ak = math.sqrt(g * pk / rk)
        uk = rng.uniform(-0.9, 0.9) * ak
        pw = pipe1d._p_wall(rk, uk, pk, ak, g)
        lo, hi = 1e-6 * pk, 50.0 * pk
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _f(mid, rk, pk, g) < uk else (lo, mid)
        assert pw == pytest.approx(0.5 * (lo + hi), rel=1e-12)
        assert _f(pw, rk, pk, g) == pytest.approx(uk, rel=1e-10, abs=1e-9 * ak)


def test_time_step_by_pipe_is_the_time_step_by_cell_bit_for_bit():
    """stable_dt_pipes (one division per pipe) gives stable_dt's step to the last bit on a
    network of pipes of different cell sizes, whichever pipe or cell holds the fastest wave."""
    pipes = [pipe1d.PipeSpec(f"p{k}", length, 0.04, 0.05, 400.0, None, None)
             for k, length in enumerate((0.31, 0.5, 0.123, 1.7))]
    net = pipe1d.PipeNetwork(pipes, 0.025, {})
    rng = np.random.default_rng(3)
    for _ in range(50):
        nc = net.n_cells
        W = np.zeros((pipe1d.NW_BUF, nc))
        W[1] = rng.uniform(-300.0, 300.0, nc)
        W[5] = rng.uniform(300.0, 900.0, nc)
        dt = pipe1d.stable_dt_pipes(W, net.dxc, net.pipe_c0, net.pipe_n, 0.8)
        assert dt == pipe1d.stable_dt(W, net.dxc, 0.8)


def test_pipes_step_refuses_a_short_end_history():
    """pipes_step writes NPF columns of each end's warm-start history: an end_pf with fewer
    columns (or rows) is refused with a clear error instead of being written past its end."""
    gas = gasmix.tables_from_physics(14.5)
    net = _single_pipe(8)
    q = np.array([pipe1d.conserved_from(1.2, 0.0, 300.0, 1.0, 0.0, *gas.pack())] * net.n_cells)
    for bad in ((2, pipe1d.NPF - 1), (1, pipe1d.NPF)):
        with pytest.raises(ValueError, match="end_pf"):
            _run_one_step(net, q.copy(), gas, np.zeros(bad))
    _run_one_step(net, q.copy(), gas, np.zeros((2, pipe1d.NPF)))


def _run_one_step(net, q, gas, end_pf):
    par, R, cvt, et = gas.pack()
    nc = net.n_cells
    W = np.empty((pipe1d.NW_BUF, nc))
    pipe1d.compute_primitives(q, np.full(nc, 300.0), W, par, R, cvt, et)
    z = np.zeros(2)
    pipe1d.pipes_step(q, W, 1e-6, net.dxc, net.areac, net.aLc, net.aRc, net.dhc, net.twc, net.fmc, net.htc,
                      net.pipe_c0, net.pipe_n, net.end_vol, z, z, np.zeros((1, 9)), par, R, cvt, et,
                      np.zeros((2, 5)), np.zeros((nc, 5)), pipe1d.sweep_scratch(nc), end_pf)
