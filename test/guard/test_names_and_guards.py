"""Pure checks: output names, bag paths, type names, stream guard, parameter rules, topic guard."""

import os

import pytest

from residual_estimator_ros.guard import PublisherRef, StreamGuard, Verdict, foreign_publishers, make_publisher_id
from residual_estimator_ros.guard.params import ParamRule
from residual_estimator_ros.record.names import (UnsafeNameError, check_type_name, installed_msg_file,
                                                 is_importable_type, path_inside, validate_output_name)


@pytest.mark.parametrize("name", ["rgf_20261217_120000", "session-1", "a.b_c"])
def test_good_output_names(name):
    assert validate_output_name(name) == name


@pytest.mark.parametrize("name,why", [("../../x", "separator"), ("/tmp/x", "absolute"), ("a/b", "separator"),
                                      ("..", ".."), ("x..y", ".."), ("", "non-empty"), ("a\\b", "separator"),
                                      ("~root", "absolute"), ("a b", "only letters")])
def test_bad_output_names(name, why):
    with pytest.raises(UnsafeNameError, match=why):
        validate_output_name(name, "bag_name")


def test_path_inside(tmp_path):
    (tmp_path / "b").mkdir()
    assert path_inside(tmp_path / "b", "b_0.mcap") == (tmp_path / "b" / "b_0.mcap").resolve()
    for bad in ("../../../../etc/hostname", "/etc/passwd", "../b2/x.mcap"):
        with pytest.raises(UnsafeNameError):
            path_inside(tmp_path / "b", bad)
    os.symlink("/etc", tmp_path / "b" / "link")
    with pytest.raises(UnsafeNameError, match="outside"):
        path_inside(tmp_path / "b", "link/passwd")


def test_type_names():
    assert check_type_name("residual_estimator_msgs/msg/RealTimeRgf") == ("residual_estimator_msgs", "RealTimeRgf")
    assert is_importable_type("diagnostic_msgs/msg/DiagnosticArray")
    assert installed_msg_file("std_msgs/msg/Header").name == "Header.msg"
    for bad in ("this/msg/X", "os/msg/Path", "../x/msg/Y", "std_msgs/srv/Header", "std_msgs/msg/header",
                "std_msgs/Header", "Std/msg/X", "a.b/msg/X", ""):
        assert not is_importable_type(bad), bad
    with pytest.raises(UnsafeNameError, match="not an installed interface"):
        installed_msg_file("this/msg/X")


def test_msg_class_never_imports_a_non_interface(monkeypatch):
    import sys

    from residual_estimator_ros.nodes.common import msg_class

    sys.modules.pop("this", None)
    with pytest.raises(ValueError):
        msg_class("this/msg/X")
    assert "this" not in sys.modules  # the standard-library module was never imported


def test_stream_guard_follows_one_stream():
    g = StreamGuard(switch_after_s=2.0)
    a = make_publisher_id("rgf_rtmodel")
    b = make_publisher_id("rgf_rtmodel")      # a second rtmodel (or a rogue copying the name)
    assert a != b and a.startswith("rgf_rtmodel/")
    assert g.check(a, 1, 0.0) is Verdict.ACCEPT
    assert g.check(a, 2, 0.1) is Verdict.ACCEPT
    assert g.check(b, 1, 0.15) is Verdict.FOREIGN         # interleaved stream: never mixed
    assert g.check(a, 2, 0.2) is Verdict.REPLAYED         # repeat
    assert g.check(a, 1, 0.2) is Verdict.REPLAYED         # older
    assert g.check(a, 5, 0.3) is Verdict.ACCEPT and g.gaps == 2
    assert g.check("rogue/123", 6, 0.3) is Verdict.FOREIGN
    assert g.check("", 7, 0.3) is Verdict.UNSTAMPED and g.check(a, 0, 0.3) is Verdict.UNSTAMPED
    assert g.check(b, 1, 3.0) is Verdict.ACCEPT           # a restarted rtmodel after 2 s of silence
    assert g.check(a, 6, 3.1) is Verdict.FOREIGN          # the old stream now is foreign
    assert g.rejected == {"foreign": 3, "replayed": 2, "unstamped": 2}
    assert g.rejected_total() == 7 and g.last_rejected.startswith("foreign: rgf_rtmodel/")
    # a copied id with a made-up number cannot lock the live stream out ...
    assert g.check(b, 5000, 3.2) is Verdict.FOREIGN and g.check(b, 2, 3.25) is Verdict.ACCEPT
    # ... but after a silence (a stalled consumer) a big jump is a gap
    assert g.check(b, 5000, 10.0) is Verdict.ACCEPT and g.last_sequence == 5000


def test_foreign_publishers():
    pubs = [PublisherRef("rgf_rtmodel"), PublisherRef("evil", "/x"), PublisherRef("rgf_rtmodel", "/ns")]
    # relative names are nodes in the guarded node's namespace: the one in /ns is foreign to /
    assert foreign_publishers(pubs, ["rgf_rtmodel"]) == ["/ns/rgf_rtmodel", "/x/evil"]
    assert foreign_publishers(pubs, ["rgf_rtmodel"], "/ns") == ["/rgf_rtmodel", "/x/evil"]
    assert foreign_publishers(pubs, ["rgf_rtmodel", "/ns/rgf_rtmodel", "/x/evil"]) == []
    assert foreign_publishers(pubs, ["/rgf_rtmodel", "rgf_rtmodel", "/x/evil"], "/ns") == []
    assert foreign_publishers(pubs, ["*"]) == []
    assert foreign_publishers([], ["a"]) == []


def test_param_rules():
    r = ParamRule(float, 0.1, 10.0)
    assert r.problem("p", 1.0) is None and r.problem("p", 2) is None
    assert "in [0.1, 10.0]" in r.problem("p", 0.0)
    assert "must be float" in r.problem("p", "1")
    assert "finite" in r.problem("p", float("nan"))
    c = ParamRule(str, choices=("retry", "stop"))
    assert c.problem("on_write_error", "stop") is None and "one of" in c.problem("on_write_error", "x")
    assert "must be int" in ParamRule(int, 0, 5).problem("n", True)
