"""Live view: a WebSocket client on loopback sees every channel, and decodes one JSON and one CDR message.

The client speaks the Foxglove WebSocket protocol itself (websockets library): serverInfo and
advertise (JSON text frames), subscribe, then binary message-data frames (opcode 1,
subscription id u32, log time u64, payload)."""

from __future__ import annotations

import json
import struct
import threading

import pytest

from residual_estimator_ros.liveview import payloads as P
from residual_estimator_ros.nodes.common import data_qos

from helpers.rosutil import wait_for
from helpers.topics import DIAGNOSTICS, ESTIMATE, PRESSURE, REALTIME, WINDOW

pytestmark = pytest.mark.ros


class Client(threading.Thread):
    """Foxglove WebSocket client: collects advertised channels, subscribes the wanted topics."""

    def __init__(self, url: str, want: list[str]):
        super().__init__(daemon=True)
        self.url, self.want = url, want
        self.channels: dict[str, dict] = {}
        self.server_info: dict = {}
        self.data: dict[str, list[bytes]] = {}
        self.subscribed = threading.Event()
        self.stop = threading.Event()
        self.error: Exception | None = None

    def run(self) -> None:
        from websockets.sync.client import connect

        try:
            with connect(self.url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], open_timeout=20) as ws:
                sub_topic: dict[int, str] = {}
                while not self.stop.is_set():
                    try:
                        msg = ws.recv(timeout=0.2)
                    except TimeoutError:
                        continue
                    if isinstance(msg, str):
                        j = json.loads(msg)
                        if j.get("op") == "serverInfo":
                            self.server_info = j
                        elif j.get("op") == "advertise":
                            for ch in j["channels"]:
                                self.channels[ch["topic"]] = ch
                            if not self.subscribed.is_set() and all(t in self.channels for t in self.want):
                                subs = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in enumerate(self.want)]
                                sub_topic = {i: t for i, t in enumerate(self.want)}
                                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                                self.subscribed.set()
                    elif msg and msg[0] == 0x01:
                        sid, _t = struct.unpack_from("<IQ", msg, 1)
                        self.data.setdefault(sub_topic[sid], []).append(bytes(msg[13:]))
        except Exception as exc:  # reported by the test
            self.error = exc


def test_liveview_channels_and_decoded_messages(ros_context):
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import RealTimeRgf, ResidualEstimate

    from residual_estimator_ros.liveview.layout import layout_topics
    from residual_estimator_ros.nodes.graph import Graph

    g = Graph(ros_context, ["liveview"], {"rgf_liveview": {"port": 0, "diagnostics_period_s": 0.2}})
    lv = g["liveview"]
    assert lv.url.startswith("ws://127.0.0.1:")
    feeder = Node("feeder", context=ros_context)
    pub_rt = feeder.create_publisher(RealTimeRgf, REALTIME, data_qos())
    pub_est = feeder.create_publisher(ResidualEstimate, ESTIMATE, data_qos())
    ex = g._executor()
    ex.add_node(feeder)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    client = Client(lv.url, [P.RGF_ESTIMATE, REALTIME, P.STATUS])
    client.start()
    try:
        wait_for(lambda: client.subscribed.is_set() or client.error, spin, timeout_s=60, what="advertise")
        assert client.error is None, client.error
        advertised = set(client.channels)
        assert {PRESSURE, REALTIME, ESTIMATE, WINDOW, DIAGNOSTICS, P.RGF_REALTIME, P.RGF_ESTIMATE,
                P.STATUS} <= advertised
        assert layout_topics() <= advertised          # the shipped layout reads only what is served
        assert client.channels[REALTIME]["encoding"] == "cdr"
        assert client.channels[REALTIME]["schemaName"] == "residual_estimator_msgs/msg/RealTimeRgf"
        assert "float64 rgf" in client.channels[REALTIME]["schema"]
        wait_for(lambda: pub_rt.get_subscription_count() >= 1 and pub_est.get_subscription_count() >= 1, spin,
                 what="discovery")
        est = ResidualEstimate(first_cycle=11, last_cycle=20, cylinder=0, rgf=0.21, rgf_sigma=0.02,
                               converged=True, status="ok")
        rt = RealTimeRgf(cycle=20, rgf=0.2, in_range=True, valid=True, calibration_id="x")

        def got() -> bool:
            pub_est.publish(est)
            pub_rt.publish(rt)
            return bool(client.data.get(P.RGF_ESTIMATE)) and bool(client.data.get(REALTIME)) \
                and bool(client.data.get(P.STATUS))

        wait_for(got, spin, timeout_s=60, what=f"live-view messages (have {sorted(client.data)})")
        j = json.loads(client.data[P.RGF_ESTIMATE][0])
        assert j == {"first_cycle": 11, "last_cycle": 20, "cylinder": 0, "rgf": 0.21, "rgf_sigma": 0.02,
                     "rgf_lo": pytest.approx(0.19), "rgf_hi": pytest.approx(0.23), "converged": True, "status": "ok"}
        m = deserialize_message(client.data[REALTIME][0], RealTimeRgf)
        assert m.cycle == 20 and m.rgf == 0.2 and m.calibration_id == "x"
        s = json.loads(client.data[P.STATUS][0])
        assert s["level"] in ("ok", "warn", "error") and s["node"]
    finally:
        client.stop.set()
        client.join(timeout=10)
        ex.remove_node(feeder)
        feeder.destroy_node()
        g.close()


def test_a_failed_estimate_has_no_band():
    j = P.estimate_payload(1, 10, 0, float("nan"), 0.02, False, "window rejected: x")
    assert j["rgf"] is None and j["rgf_lo"] is None and j["rgf_hi"] is None and not j["converged"]
    json.dumps(j, allow_nan=False)   # valid JSON (no NaN)


def test_shipped_layout_is_the_generated_one():
    from residual_estimator_ros.liveview.layout import layout_dict
    from residual_estimator_ros.paths import config_dir

    shipped = json.loads((config_dir() / "liveview" / "rgf_liveview_layout.json").read_text())
    assert shipped == layout_dict()
