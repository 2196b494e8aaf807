"""Valve lift from cam parameters, discharge coefficients, compressible orifice flow.

Lift model (symmetric cam, angles in crank degrees): an opening/closing ramp
of constant velocity (height ``ramp_height_m`` over ``ramp_deg``) followed by a
half-cosine main event up to ``max_lift_m + lash_m`` at the cam centre. The
valve lift is the cam lift minus the lash (zero where negative). The cam's
half-width is chosen so that, at the nominal lash, the valve lift crosses the
event threshold (``threshold_m``, e.g. 0.1 mm) exactly ``duration_deg`` apart:
"duration" and the quoted IVO/IVC/EVO/EVC are threshold events. A lash
perturbation then moves the events, as on a real engine.

``event_reference`` says which lift the threshold applies to: ``"valve"`` (valve
lift, i.e. cam lift minus lash, the usual test-bench convention) or ``"cam"``
(cam lift before lash, the convention of 1-D simulation lift arrays such as
GT-Power's, where a threshold of 0 puts the event at the start of the opening
ramp and the valve leaves its seat a little later, once the ramp has taken up
the lash).

Flow area: ``A_eff = Cd(L/D) * n_valves * pi * D * L`` (curtain area), Cd from
tables vs L/D, separate for forward (port -> cylinder for intake,
cylinder -> port for exhaust) and reverse flow.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CamProfile:
    """One cam lobe. Angles in crank degrees, lifts in m.

    duration_deg: threshold-to-threshold duration at the nominal lash.
    max_lift_m: peak valve lift at the nominal lash.
    centre_deg: angle of peak lift with the phaser parked, in [0, 720).
    ramp_height_m, ramp_deg: constant-velocity ramp (cam side).
    lash_m: nominal effective lash; threshold_m: valve-event lift threshold (m).
    event_reference: "valve" (threshold on valve lift) or "cam" (on cam lift, before lash).
    """

    name: str
    duration_deg: float
    max_lift_m: float
    centre_deg: float
    ramp_height_m: float = 0.3e-3
    ramp_deg: float = 25.0
    lash_m: float = 0.08e-3
    threshold_m: float = 0.1e-3
    event_reference: str = "valve"

    def __post_init__(self) -> None:
        if not (0.0 < self.duration_deg < 400.0):
            raise ValueError(f"cam {self.name}: duration {self.duration_deg} deg out of range")
        if self.event_reference not in ("valve", "cam"):
            raise ValueError(f"cam {self.name}: event_reference must be 'valve' or 'cam', "
                             f"got {self.event_reference!r}")
        # a valve-lift threshold of 0 has no defined crossing; a cam-lift threshold of 0 is the
        # ramp start
        lo_ok = self.threshold_m >= 0.0 if self.event_reference == "cam" else self.threshold_m > 0.0
        if not (self.max_lift_m > self.threshold_m and lo_ok):
            raise ValueError(f"cam {self.name}: threshold {self.threshold_m} m must be in "
                             f"{'[0' if self.event_reference == 'cam' else '(0'}, max lift)")
        if self.ramp_height_m < 0 or self.ramp_deg <= 0:
            raise ValueError(f"cam {self.name}: ramp height/angle invalid")

    @property
    def half_width_deg(self) -> float:
        """Cam-side half-width (crank deg) from centre to the start of the ramp."""
        lc = self.max_lift_m + self.lash_m
        # cam lift at the event
        target = self.threshold_m if self.event_reference == "cam" else self.lash_m + self.threshold_m
        half = 0.5 * self.duration_deg
        if target <= self.ramp_height_m:
            return half + self.ramp_deg * target / self.ramp_height_m
        xi = 2.0 / np.pi * np.arcsin(np.sqrt((target - self.ramp_height_m) / (lc - self.ramp_height_m)))
        return self.ramp_deg + half / (1.0 - xi)

    def open_deg(self, phase_shift_deg: float = 0.0) -> float:
        """Threshold opening angle (deg) with the cam shifted later by phase_shift_deg."""
        return self.centre_deg + phase_shift_deg - 0.5 * self.duration_deg

    def close_deg(self, phase_shift_deg: float = 0.0) -> float:
        """Threshold closing angle (deg) with the cam shifted later by phase_shift_deg."""
        return self.centre_deg + phase_shift_deg + 0.5 * self.duration_deg

    def lift(self, theta_deg: np.ndarray, shift_deg: float = 0.0, lash_m: float | None = None) -> np.ndarray:
        """Valve lift (m) at theta_deg with the cam centre moved later by shift_deg."""
        th = np.ascontiguousarray(theta_deg, dtype=np.float64)
        out = np.empty_like(th)
        lash = self.lash_m if lash_m is None else lash_m
        if lash < 0:
            raise ValueError("lash must be >= 0")
        cam_lift_fill(th, self.centre_deg + shift_deg, self.half_width_deg, self.ramp_deg,
                      self.ramp_height_m, self.max_lift_m + self.lash_m, lash, out)
        return out


@njit(cache=True)
def cam_lift_fill(theta_deg, centre, half_width, ramp_deg, ramp_h, cam_peak, lash, out):
    """Valve lift (m) = max(cam lift - lash, 0) on the angles theta_deg (720-periodic)."""
    main = half_width - ramp_deg
    for i in range(theta_deg.shape[0]):
        phi = (theta_deg[i] - centre) % 720.0
        if phi > 360.0:
            phi -= 720.0
        phi = abs(phi)
        if phi >= half_width:
            cl = 0.0
        elif phi >= main:
            cl = ramp_h * (half_width - phi) / ramp_deg
        else:
            xi = (main - phi) / main
            s = np.sin(0.5 * np.pi * xi)
            cl = ramp_h + (cam_peak - ramp_h) * s * s
        lv = cl - lash
        out[i] = lv if lv > 0.0 else 0.0


@dataclass(frozen=True)
class CdTable:
    """Discharge coefficient vs L/D (based on the curtain area pi*D*L)."""

    l_over_d: tuple[float, ...]
    cd_forward: tuple[float, ...]
    cd_reverse: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.l_over_d)
        if n < 2 or len(self.cd_forward) != n or len(self.cd_reverse) != n:
            raise ValueError("Cd table columns must have the same length >= 2")
        if np.any(np.diff(self.l_over_d) <= 0):
            raise ValueError("Cd table L/D must increase")
        if min(self.cd_forward + self.cd_reverse) < 0 or max(self.cd_forward + self.cd_reverse) > 1.2:
            raise ValueError("Cd values out of [0, 1.2]")

    def cd(self, ld: np.ndarray, reverse: bool = False, low_lift_scale: float = 1.0) -> np.ndarray:
        """Cd at L/D; low_lift_scale multiplies Cd fully for L/D <= 0.1, fading
        linearly to no effect at L/D = 0.15 (low-lift Cd sensitivity)."""
        tab = self.cd_reverse if reverse else self.cd_forward
        c = np.interp(ld, self.l_over_d, tab)
        if low_lift_scale != 1.0:
            w = np.clip((0.15 - ld) / 0.05, 0.0, 1.0)
            c = c * (1.0 + (low_lift_scale - 1.0) * w)
        return c


@dataclass(frozen=True)
class ValveSet:
    """The intake (or exhaust) valves of one cylinder with their cams.

    n_valves, diameter_m (inner seat diameter: reference of L/D and curtain),
    port_diameter_m (port/pipe diameter: velocity and wetted area of the port),
    cams: name -> CamProfile (e.g. 'eivc', 'conventional'); default_cam.
    phase_min_deg/phase_max_deg: phaser authority (crank deg).
    """

    n_valves: int
    diameter_m: float
    port_diameter_m: float
    cd: CdTable
    cams: dict[str, CamProfile] = field(default_factory=dict)
    default_cam: str = ""
    phase_min_deg: float = 0.0
    phase_max_deg: float = 0.0

    def cam(self, name: str | None = None) -> CamProfile:
        key = name or self.default_cam
        if key not in self.cams:
            raise ValueError(f"unknown cam {key!r}; have {sorted(self.cams)}")
        return self.cams[key]

    def effective_areas(self, theta_deg: np.ndarray, shift_deg: float, cam: str | None = None,
                        lash_m: float | None = None, cd_low_lift_scale: float = 1.0,
                        reverse_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lift m, A_eff forward m^2, A_eff reverse m^2) at theta_deg.

        shift_deg moves the cam later (exhaust retard = +, intake advance = -).
        reverse_scale multiplies the reverse-flow area (residual mode b)."""
        lift = self.cam(cam).lift(theta_deg, shift_deg, lash_m)
        ld = lift / self.diameter_m
        curtain = self.n_valves * np.pi * self.diameter_m * lift
        af = self.cd.cd(ld, False, cd_low_lift_scale) * curtain
        ar = self.cd.cd(ld, True, cd_low_lift_scale) * curtain * reverse_scale
        return lift, af, ar


# --------------------------------------------------------- orifice flow (njit)
PR_LINEAR = 2e-3  # pressure-ratio band below 1 where orifice flow is linearised


@njit(cache=True)
def orifice_mdot(p_up, t_up, r_up, gamma_up, p_down, a_eff):
    """Isentropic compressible flow through an orifice, kg/s (>= 0).

    p_up, t_up: upstream stagnation pressure (Pa) and temperature (K);
    r_up (J/kg/K), gamma_up of the upstream gas; p_down static (Pa);
    a_eff = Cd * A (m^2). Chokes below the critical pressure ratio; linear in
    (p_up - p_down) for p_down/p_up > 1 - PR_LINEAR."""
    if a_eff <= 0.0 or p_down >= p_up:
        return 0.0
    g = gamma_up
    pr = p_down / p_up
    lin = 1.0
    if pr > 1.0 - PR_LINEAR:
        # linear in dp below 0.2 % of p_up: removes the infinite slope of the
        # sqrt law at dp -> 0 (stiffness of explicit integration)
        lin = (1.0 - pr) / PR_LINEAR
        pr = 1.0 - PR_LINEAR
    # choked below pr_crit = (2/(g+1))^(g/(g-1)), which falls with g (0.585 at
    # g = 1.1, 0.607 as g -> 1): its pow is skipped at the usual subsonic ratios
    # (hot loop; exp/log also cost less than pow)
    if pr < 0.6 or g < 1.1:
        pr_crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
        if pr < pr_crit:
            pr = pr_crit
    q = np.exp(np.log(pr) / g)
    psi2 = 2.0 * g / (g - 1.0) * (q * q - pr * q)
    if psi2 < 0.0:
        psi2 = 0.0
    return lin * a_eff * p_up / np.sqrt(r_up * t_up) * np.sqrt(psi2)


@njit(cache=True)
def valve_mdot(p_port, t_port, r_port, g_port, p_cyl, t_cyl, r_cyl, g_cyl, a_fwd, a_rev, intake):
    """Signed valve mass flow, kg/s, positive INTO the cylinder.

    For an intake valve (intake=True) forward = port -> cylinder and uses a_fwd;
    for an exhaust valve forward = cylinder -> port and uses a_fwd. Upstream
    properties are those of the side the gas comes from."""
    if p_port >= p_cyl:
        a = a_fwd if intake else a_rev
        return orifice_mdot(p_port, t_port, r_port, g_port, p_cyl, a)
    a = a_rev if intake else a_fwd
    return -orifice_mdot(p_cyl, t_cyl, r_cyl, g_cyl, p_port, a)


def orifice_mdot_closed_form(p_up: float, t_up: float, r: float, gamma: float, p_down: float,
                             a_eff: float) -> float:
    """Textbook expressions (Heywood 1988, App. C) written independently of
    orifice_mdot, for tests: choked and subsonic branches."""
    g = gamma
    crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
    pr = p_down / p_up
    if pr <= crit:
        return a_eff * p_up / np.sqrt(r * t_up) * np.sqrt(g) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
    return (a_eff * p_up / np.sqrt(r * t_up) * pr ** (1.0 / g)
            * np.sqrt(2.0 * g / (g - 1.0) * (1.0 - pr ** ((g - 1.0) / g))))
