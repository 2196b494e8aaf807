"""The interface definitions say the unit (or 'dimensionless'/'fraction') of every numeric field."""

import re
from pathlib import Path

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
NUMERIC = re.compile(r"^(float64|float32|u?int\d+)(\[\])?\s+[a-z_0-9]+\s*(#.*)?$")
UNITISH = re.compile(r"\b(Pa|K|kg|kg/s|deg|rev/min|fraction|dimensionless|0\.\.1|1\.\.N|one of|s|ns)\b")


def test_every_numeric_field_has_a_unit_comment():
    files = sorted(MSG_DIR.glob("*.msg"))
    assert len(files) == 5
    for path in files:
        for line in path.read_text().splitlines():
            line = line.strip()
            if not line or line.startswith("#") or "=" in line.split("#")[0]:
                continue
            if NUMERIC.match(line):
                comment = line.partition("#")[2]
                assert comment and UNITISH.search(comment), f"{path.name}: no unit in '{line}'"


def test_rgf_info_selftest():
    from residual_estimator_ros.nodes.selftest import selftest

    assert selftest() == []
