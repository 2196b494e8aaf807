"""CO2-sampling RGF (docs/method.md §5) against a hand-computed mixture built by counting moles."""

import math

import pytest

from residual_estimator_ros.estimate.co2 import W_AIR, FuelSpec, exhaust_composition, rgf_from_co2, stoich_afr

# Hand case: fuel CH2 (a C7H14-like olefin, 98.19 g/mol), AFR 15 (slightly lean).
# Per mol of fuel carbon: fuel 14.027 g; air 15 * 14.027 / 28.960 = 7.26537 mol;
# O2 1.52210 -> products CO2 1, H2O 1, O2 0.02210, N2 5.67571, Ar 0.06757
# total 7.76538 mol, mass 224.432 g -> W_exh 28.902 g/mol, x_CO2,exh 0.128777.
FUEL = FuelSpec(h_to_c=2.0, w_molecule=0.09819)
AFR = 15.0
X_EXH_HAND = 0.128777
W_EXH_HAND = 0.028902


def _sample(rgf_true: float, egr: float, with_fuel: bool) -> float:
    """CO2 molar fraction of a cylinder sample, counting moles of each component (kg basis: 1 kg air)."""
    m_air, m_fuel = 1.0, 1.0 / AFR
    m_egr = egr / (1.0 - egr)
    fresh = m_air + m_fuel + m_egr if with_fuel else m_air + m_egr
    m_res = rgf_true * fresh / (1.0 - rgf_true)
    burned_kg = m_res + m_egr
    mol_burned = burned_kg / W_EXH_HAND
    mol_co2 = mol_burned * X_EXH_HAND
    mol_air = m_air / 0.028960
    mol_fuel = m_fuel / FUEL.w_molecule if with_fuel else 0.0
    return mol_co2 / (mol_burned + mol_air + mol_fuel)


def test_exhaust_matches_hand_calculation():
    p = exhaust_composition(AFR, FUEL)
    n = sum(p.values())
    assert p["CO2"] / n == pytest.approx(X_EXH_HAND, rel=2e-5)
    assert p["O2"] == pytest.approx(0.02210, abs=2e-5)
    assert stoich_afr(FUEL) == pytest.approx(14.782, abs=2e-3)   # 1.5/0.2095*28.960/14.027


@pytest.mark.parametrize("rgf_true", [0.05, 0.2, 0.45])
def test_homogeneous_no_egr_recovers_rgf_and_paper_formula(rgf_true):
    xc = _sample(rgf_true, 0.0, True)
    res = rgf_from_co2(xc, X_EXH_HAND, AFR, FUEL)
    assert res.rgf == pytest.approx(rgf_true, abs=2e-5)
    # the paper's form: RGF = (x_cyl/x_exh) (W_exh/W_cyl)
    assert res.rgf == pytest.approx(xc / X_EXH_HAND * res.w_exh / res.w_cyl, rel=1e-12)
    assert res.burned_gas_fraction == pytest.approx(res.rgf, rel=1e-12)


def test_egr_and_stratified_definitions():
    xc = _sample(0.15, 0.10, True)
    res = rgf_from_co2(xc, X_EXH_HAND, AFR, FUEL, egr_fraction=0.10)
    assert res.rgf == pytest.approx(0.15, abs=2e-5)
    assert res.burned_gas_fraction > res.rgf + 0.07
    # stratified sample (no fuel): rgf is M_r/(M_a+M_egr+M_r)
    xs = _sample(0.30, 0.0, False)
    rs = rgf_from_co2(xs, X_EXH_HAND, AFR, FUEL, charge="stratified")
    assert rs.rgf == pytest.approx(0.30, abs=2e-5)
    assert rs.rgf_no_fuel == rs.rgf
    # the two definitions differ by about 1 % RGF at these values (docs/method.md §5)
    assert 0.005 < rs.rgf_no_fuel - rs.rgf_with_fuel < 0.02
    m_r = 0.3 / 0.7  # per kg air
    assert rs.rgf_with_fuel == pytest.approx(m_r / (m_r + 1 + 1 / AFR), rel=1e-4)


def test_rich_exhaust_conserves_atoms():
    p = exhaust_composition(12.0, FUEL)
    assert p["CO"] > 0 and p["H2"] > 0 and p["O2"] == 0.0
    assert p["CO2"] + p["CO"] == pytest.approx(1.0)
    assert 2 * p["H2O"] + 2 * p["H2"] == pytest.approx(2.0)
    o2_in = 0.2095 * 12.0 * FUEL.w_per_carbon / W_AIR
    assert 2 * p["CO2"] + p["CO"] + p["H2O"] == pytest.approx(2 * o2_in)
    assert p["CO"] * p["H2O"] / (p["CO2"] * p["H2"]) == pytest.approx(3.5, rel=1e-6)


def test_bad_input_is_rejected():
    with pytest.raises(ValueError):
        rgf_from_co2(0.2, 0.1, AFR, FUEL)
    with pytest.raises(ValueError):
        rgf_from_co2(0.01, 0.12, -1.0, FUEL)
    with pytest.raises(ValueError):
        rgf_from_co2(0.001, 0.12, AFR, FUEL, egr_fraction=0.3)   # less CO2 than the EGR implies


def test_cli_json(capsys):
    import json

    from residual_estimator_ros.cli import main

    assert main(["co2", "--x-co2-cyl", "0.02", "--x-co2-exh", "0.13", "--afr", "14.6", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0.1 < out["rgf"] < 0.2 and math.isfinite(out["w_cyl"])
    assert main(["co2", "--x-co2-cyl", "0.2", "--x-co2-exh", "0.13", "--afr", "14.6"]) == 2
