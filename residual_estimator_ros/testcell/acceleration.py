"""Extrapolation of the test cell's approach to its periodic steady state (issue 11 item 4).

Opt-in (MultiCylinderEngine.accelerate, False by default): measured on the 26 GM cases and
not adopted (docs/results/testcell_kernel_speed.md, session 7). The cycle-to-cycle changes of
the RGF, trapped mass and mass balance fall by ~0.7 per cycle after the MAP ramp, and the
state that carries this slow mode is spread over the whole engine (runners' gas mass and
burned content, plenum, collectors' temperature, tailpipe mass, throttle area): moving one
part (the plenum alone to its extrapolated temperature) changed nothing.

The cycle map x_k -> x_{k+1} (the state at the cycle boundary) is therefore extrapolated as a
vector: reduced rank extrapolation (RRE) over N_SNAP successive states. With
u_j = x_{j+1} - x_j the limit is sum_j g_j x_{j+1}, g minimising |sum_j g_j u_j| (each block
of like quantities weighted to unit size) with sum g = 1: exact for a sequence with at most
N_SNAP - 2 geometric modes. Extrapolated: the pipes' conserved variables, the masses and
energies of every non-reservoir volume (cylinders, plenum, collectors, merge), the throttle
area, the fuel per cycle and the cycle-mean MAP. A proposal is refused (the oldest sample
dropped) when successive differences are not parallel (cosine < COS_MIN), |g| is large, or
a density, volume mass or the throttle would move by more than MAX_REL_JUMP. After a jump
the samples start again; the convergence test judges only the cycles that follow.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

N_SNAP = 4           # states in one extrapolation (3 differences: exact for up to 2 geometric modes)
MAX_REL_JUMP = 0.05  # largest relative move of any density, volume mass or the throttle area
COS_MIN = 0.95      # successive differences this parallel (cosine) at least: one dominant mode
MAX_COEF = 30.0      # largest |g_j|: beyond it the sequence is not a clean geometric approach


@dataclass
class CycleState:
    """The state extrapolated: pipe conserved variables (cells, 5), masses (nv, 3) and energies
    (nv) of the non-reservoir volumes, throttle area (m^2), fuel per cylinder and cycle (kg)."""

    q: np.ndarray
    vm: np.ndarray
    vu: np.ndarray
    a_throttle_m2: float
    m_fuel_kg: float = 0.0
    map_pa: float = 0.0             # the cycle's mean MAP (extrapolated with the state)

    def blocks(self) -> list[np.ndarray]:
        """The state as blocks of like quantities (each weighted to unit size in the norm)."""
        return [self.q[:, c] for c in range(self.q.shape[1])] + [self.vm.ravel(), self.vu,
                                                                 np.array([self.a_throttle_m2]),
                                                                 np.array([self.m_fuel_kg]), np.array([self.map_pa])]


def _combine(states: list[CycleState], g: np.ndarray) -> CycleState:
    return CycleState(q=sum(gi * s.q for gi, s in zip(g, states)), vm=sum(gi * s.vm for gi, s in zip(g, states)),
                      vu=sum(gi * s.vu for gi, s in zip(g, states)),
                      a_throttle_m2=float(sum(gi * s.a_throttle_m2 for gi, s in zip(g, states))),
                      m_fuel_kg=float(sum(gi * s.m_fuel_kg for gi, s in zip(g, states))),
                      map_pa=float(sum(gi * s.map_pa for gi, s in zip(g, states))))


def rre_coefficients(diffs: np.ndarray) -> np.ndarray:
    """g minimising |diffs.T @ g| with sum(g) = 1 (diffs: one weighted difference per row)."""
    G = diffs @ diffs.T
    G += np.eye(len(G)) * 1e-14 * np.trace(G)   # regularised: near-parallel differences
    w = np.linalg.solve(G, np.ones(len(G)))
    return w / w.sum()


@dataclass
class CycleExtrapolator:
    """Collects cycle-boundary states and proposes the RRE limit (see the module docstring)."""

    samples: list[CycleState] = field(default_factory=list)
    jumps: int = 0
    refused: int = 0

    def reset(self) -> None:
        """Forget the samples (after a jump, or while the set-point still moves)."""
        self.samples.clear()

    def add(self, s: CycleState) -> CycleState | None:
        """Record a cycle-boundary state; the extrapolated state to move to, or None."""
        self.samples.append(s)
        if len(self.samples) < N_SNAP:
            return None
        xs = self.samples[-N_SNAP:]
        del self.samples[:-N_SNAP]
        blocks = [x.blocks() for x in xs]
        rows = []
        for j in range(len(xs) - 1):
            d = [b1 - b0 for b0, b1 in zip(blocks[j], blocks[j + 1])]
            rows.append(d)
        # weight: each block by the size of its first difference (unit contribution per block)
        scale = [max(float(np.sqrt(np.mean(b * b))), 1e-300) for b in rows[0]]
        diffs = np.array([np.concatenate([b / s for b, s in zip(r, scale)]) for r in rows])
        cos = [float(diffs[j] @ diffs[j + 1] / max(np.linalg.norm(diffs[j]) * np.linalg.norm(diffs[j + 1]), 1e-300))
               for j in range(len(diffs) - 1)]
        if min(cos) < COS_MIN:
            self.refused += 1
            self.samples.pop(0)
            return None
        g = rre_coefficients(diffs)
        target = _combine(xs[1:], g)
        # species that are absent (no fuel past the cylinders, no air in a rich exhaust) stay
        # absent: the combination's round-off is cut at zero
        np.clip(target.vm, 0.0, None, out=target.vm)
        np.clip(target.q[:, 3:], 0.0, target.q[:, :1], out=target.q[:, 3:])
        last = xs[-1]
        ok = np.all(np.abs(g) <= MAX_COEF) and np.all(np.isfinite(target.q))
        if ok:
            rel = [np.max(np.abs(target.q[:, 0] / last.q[:, 0] - 1.0)),
                   np.max(np.abs(target.vm.sum(axis=1) / last.vm.sum(axis=1) - 1.0)),
                   abs(target.a_throttle_m2 / last.a_throttle_m2 - 1.0)]
            ok = max(rel) <= MAX_REL_JUMP and np.all(target.q[:, 0] > 0.0)
        if not ok:
            self.refused += 1
            self.samples.pop(0)
            return None
        self.reset()
        self.jumps += 1
        return target
