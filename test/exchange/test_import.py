"""MDF4/CSV import through a channel map: values, unit and crank conversion, and every kind of bad input.

The files are written by test/helpers/mdfcell.py with asammdf (or csv) directly, in the
units and crank bases of test-cell exports; the import must give back the record's SI
values. Pure layer: no ROS here (the bag side is test_roundtrip.py)."""

from __future__ import annotations

import gc
import tempfile

import numpy as np
import pytest

from residual_estimator_ros.exchange import ExchangeError
from residual_estimator_ros.exchange.channel_map import load_channel_map
from residual_estimator_ros.exchange.indicating import read_indicating

from helpers.mdfcell import map_for, synthetic_record, write_csv_pair, write_kibox_mdf4

NCYL = 2


@pytest.fixture(scope="module")
def rec():
    return synthetic_record(n_cycles=4, ncyl=NCYL)


@pytest.fixture(scope="module")
def kibox_map(tmp_path_factory):
    return load_channel_map(map_for("kibox_like", NCYL, tmp_path_factory.mktemp("map")))


def _check_same(rec, out):
    assert [a.cycle for a in out.averages] == list(rec.cycle)
    got = {(p.cycle, p.cylinder): p for p in out.pressure}
    for i, c in enumerate(rec.cycle):
        for k in range(NCYL):
            p = got[(int(c), k + 1)]
            assert p.theta_start_deg == -360.0 and p.theta_step_deg == 0.5 and not p.pegged
            np.testing.assert_allclose(p.pressure_pa, rec.pressure_pa[i, k], rtol=1e-12, atol=1e-8)
        a = out.averages[i]
        for f, r in (("intake_manifold_pressure_pa", rec.map_pa), ("exhaust_manifold_pressure_pa", rec.pexh_pa),
                     ("intake_air_temperature_k", rec.t_int_k), ("exhaust_temperature_k", rec.t_exh_tc_k),
                     ("air_mass_flow_kg_s", rec.airflow_kg_s), ("fuel_mass_flow_kg_s", rec.fuel_flow_kg_s),
                     ("engine_speed_rpm", rec.rpm), ("intake_cam_phase_deg", rec.intake_phase_deg),
                     ("exhaust_cam_phase_deg", rec.exhaust_phase_deg)):
            assert getattr(a, f) == pytest.approx(float(r[i]), rel=1e-12), f


def test_mdf4_import_gives_the_record_back_in_si(rec, kibox_map, tmp_path):
    out = read_indicating([write_kibox_mdf4(rec, tmp_path / "cell.mf4")], kibox_map)
    _check_same(rec, out)
    assert out.averages[0].egr_fraction == pytest.approx(0.05) and out.averages[0].nmep_pa == pytest.approx(3.5e5)
    assert out.dropped == []


def test_csv_import_from_a_gas_exchange_tdc_basis(rec, tmp_path):
    write_csv_pair(rec, tmp_path / "angle.csv", tmp_path / "cycle.csv")
    cmap = load_channel_map(map_for("csv_0_720", NCYL, tmp_path))
    out = read_indicating([tmp_path / "angle.csv", tmp_path / "cycle.csv"], cmap)
    _check_same(rec, out)
    assert out.averages[0].egr_fraction == 0.0  # not mapped: no external EGR


def test_a_0_720_firing_basis_is_recut_into_project_cycles(rec, tmp_path):
    """Firing TDC at 0 and cycles 0..720: the project cycle around each firing TDC is cut from the
    halves of two file cycles, the first one (no first half in the file) is dropped."""
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4", angle_shift_deg=360.0)  # file angle = project + 360
    cmap = load_channel_map(map_for("kibox_like", NCYL, tmp_path, **{"angle_domain.cycle_start_deg": 0.0,
                                                                  "angle_domain.zero": "gas_exchange_tdc"}))
    out = read_indicating([f], cmap)
    _check_same(rec, out)   # 0 = gas-exchange TDC read as such: the very same cycles


def test_a_basis_slip_is_refused(rec, kibox_map, tmp_path):
    """The same file read as if 0 were gas-exchange TDC puts the pressure peak at 360 deg."""
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    cmap = load_channel_map(map_for("kibox_like", NCYL, tmp_path, **{"angle_domain.zero": "gas_exchange_tdc"}))
    with pytest.raises(ExchangeError, match="crank basis not confirmed: the pressure peak") as e:
        read_indicating([f], cmap)
    assert e.value.channel == "AD/PCYL_1" and str(f) in str(e.value)


@pytest.mark.parametrize("change, match, channel", [
    ({"angle_domain.step_deg": 1.0}, "samples are 0.5 deg apart", "AD/PCYL_1"),
    ({"angle_domain.cycle_start_deg": -359.75}, "not on the grid of cycles", "AD/PCYL_1"),
    ({"angle_domain.cycle_start_deg": -359.0}, "spans 5 cycles of the stated basis", "AD/PCYL_1"),
    ({"angle_domain.master_unit": "deg"}, "master 'crank_angle' is in 'rad'", "AD/PCYL_1"),
    ({"angle_domain.pressure.unit": "kPa"}, "the file says 'bar', the channel map says 'kPa'", "AD/PCYL_1"),
    ({"cycle_domain.channels.intake_manifold_pressure_pa": {"name": "CD/MAP", "unit": "bar"}},
     "the file says 'kPa'", "CD/MAP"),
    ({"cycle_domain.channels.exhaust_temperature_k": {"name": "CD/T_EXHAUST", "unit": "degC"}},
     "channel not in the file", "CD/T_EXHAUST"),
])
def test_map_and_file_disagree(rec, tmp_path, change, match, channel):
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    cmap = load_channel_map(map_for("kibox_like", NCYL, tmp_path, **change))
    with pytest.raises(ExchangeError, match=match) as e:
        read_indicating([f], cmap)
    assert e.value.channel == channel and e.value.path == str(f)


def test_an_unstated_unit_slip_is_caught_by_the_value_checks(kibox_map, tmp_path):
    """A file without units whose pressure is really Pa while the map says bar: 1e5 too large."""
    rec_pa = synthetic_record(n_cycles=4, ncyl=NCYL)
    rec_pa.arrays["pressure_pa"] = rec_pa.pressure_pa * 1e5   # bar-stored values of Pa
    f = write_kibox_mdf4(rec_pa, tmp_path / "cell_pa.mf4", pressure_unit="")
    with pytest.raises(ExchangeError, match="pressure_out_of_range") as e:
        read_indicating([f], kibox_map)
    assert e.value.channel == "AD/PCYL_1"


def test_a_time_master_is_not_a_crank_angle(rec, kibox_map, tmp_path):
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4", time_master=True)
    with pytest.raises(ExchangeError, match="is a time master, not crank angle") as e:
        read_indicating([f], kibox_map)
    assert e.value.channel == "AD/PCYL_1"


def test_a_missing_cylinder_channel_is_named(rec, kibox_map, tmp_path):
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4", drop=("AD/PCYL_2",))
    with pytest.raises(ExchangeError, match="channel not in the file") as e:
        read_indicating([f], kibox_map)
    assert e.value.channel == "AD/PCYL_2"


# asammdf's MDF4.__del__ trips over the half-built object of a file it refused; that is its
# clean-up, not ours, and the refusal itself is what is tested
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_malformed_files(rec, kibox_map, tmp_path, monkeypatch):
    system_tmp = tmp_path / "system_tmp"   # what asammdf and tempfile take for /tmp in this test
    system_tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(system_tmp))
    bad = tmp_path / "broken.mf4"
    bad.write_bytes(b"MDF     4.10    " + bytes(range(256)) * 4)
    with pytest.raises(ExchangeError, match="not a readable MDF file") as e:
        read_indicating([bad], kibox_map)
    assert e.value.path == str(bad)
    # the header's flags say "unfinalised": asammdf copied the file to finalise it; nothing is left
    assert list(system_tmp.iterdir()) == []
    good = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    cut = tmp_path / "cut.mf4"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 3])
    with pytest.raises(ExchangeError, match=str(cut)):
        read_indicating([cut], kibox_map)
    read_indicating([good], kibox_map)     # closes its tables: their temporary folders are gone
    assert list(system_tmp.iterdir()) == []
    write_csv_pair(rec, tmp_path / "angle.csv", tmp_path / "cycle.csv")
    text = (tmp_path / "cycle.csv").read_text().splitlines()
    text[2] = text[2].replace(text[2].split(",")[3], "n/a", 1)
    (tmp_path / "cycle.csv").write_text("\n".join(text) + "\n")
    cmap = load_channel_map(map_for("csv_0_720", NCYL, tmp_path))
    with pytest.raises(ExchangeError, match="line 3: 'n/a' is not a number") as e:
        read_indicating([tmp_path / "angle.csv", tmp_path / "cycle.csv"], cmap)
    assert e.value.channel == "P_EXH [mbar]"
    gc.collect()   # asammdf's refused objects are cleaned up here, under this test's warning filter


def test_channel_map_mistakes(tmp_path):
    from residual_estimator_ros.exchange.channel_map import parse_channel_map

    import yaml

    from residual_estimator_ros.paths import config_dir

    d = yaml.safe_load((config_dir() / "exchange" / "kibox_like.yaml").read_text())
    d["cycle_domain"]["channels"]["exhaust_temperature_k"]["unit"] = "bar"
    with pytest.raises(ExchangeError, match="unit 'bar' is not a temperature unit"):
        parse_channel_map(d, "m.yaml")
    d = yaml.safe_load((config_dir() / "exchange" / "kibox_like.yaml").read_text())
    del d["cycle_domain"]["channels"]["air_mass_flow_kg_s"]
    with pytest.raises(ExchangeError, match="the estimator needs \\['air_mass_flow_kg_s'\\]"):
        parse_channel_map(d, "m.yaml")
    with pytest.raises(ExchangeError, match="channel map not found"):
        load_channel_map(tmp_path / "none.yaml")
