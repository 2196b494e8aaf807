"""Helpers of the real-time model tests (unique module name: test dirs are not packages)."""

import numpy as np
from residual_estimator_ros.rtmodel.model import RtModel


def random_model(form: str, seed: int = 0, n=(3, 3, 4), domain: bool = False) -> RtModel:
    """A model with smooth random tables (positive, plausible RGF magnitudes); domain: non-box P_int limit."""
    rng = np.random.default_rng(seed)
    rpm = np.linspace(1000.0, 3000.0, n[0])
    ip = np.linspace(0.0, 40.0, n[1])
    ep = np.linspace(0.0, 40.0, n[2])
    scale = {"fox": (0.01, 0.03, 0.02), "fox_ratio": (0.01, 0.04, 0.02), "flow_ratio": (0.01, 0.04, 0.02),
             "flow": (0.01, 0.02, 0.01),
             # log link: s = ln RGF, A0 negative (RGF 0.002-0.6 over the box)
             "flow_log": (-6.0, 0.1, 0.1)}[form]
    coef = rng.uniform(0.2, 1.0, (n[0], n[1], n[2], 3)) * np.array(scale)
    # Domain lower limit rising with overlap (as when high-overlap, low-MAP points do not fire).
    plo = 3.0e4 + 4.0e4 * (ip[None, :, None] + ep[None, None, :]) / 80.0 * rng.uniform(0.5, 1.0, (n[0], 1, 1))
    plo = np.broadcast_to(plo, (n[0], n[1], n[2])).copy() if domain else None
    return RtModel(form=form, rpm=rpm, intake_phase_deg=ip, exhaust_phase_deg=ep, coef=coef,
                   p_int_range_pa=(3.0e4, 9.5e4), p_exh_range_pa=(1.0e5, 1.1e5), engine="test",
                   p_int_min_pa=plo)


