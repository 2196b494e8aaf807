"""Docs stand alone: no citation of an external SPEC file; every docs/method.md section cited exists."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCOPE = ["README.md", "docs", "residual_estimator_ros", "config", "msg_defs", "test", "tools", "Makefile", "bags"]
TEXT = {".md", ".py", ".yaml", ".yml", ".msg", ".txt", ".json", ""}


def _files():
    for s in SCOPE:
        p = ROOT / s
        for f in [p] if p.is_file() else p.rglob("*"):
            if f.is_file() and f.suffix in TEXT and "__pycache__" not in f.parts and f.name != "test_docs.py":
                yield f


def test_no_external_spec_citations():
    hits = [f"{f.relative_to(ROOT)}:{i}" for f in _files()
            for i, line in enumerate(f.read_text(errors="replace").splitlines(), 1) if re.search(r"\bSPEC\b", line)]
    assert not hits, f"cite docs/method.md instead of SPEC: {hits}"


def test_cited_method_sections_exist():
    heads = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", (ROOT / "docs" / "method.md").read_text(), re.M))
    cited = set()
    for f in _files():
        for m in re.finditer(r"docs/method\.md (?:§|sections? )(\d+(?:\.\d+)?)", f.read_text(errors="replace")):
            cited.add((m.group(1), str(f.relative_to(ROOT))))
    missing = sorted((n, f) for n, f in cited if n not in heads)
    assert cited and not missing, f"sections cited but not in docs/method.md: {missing}"
