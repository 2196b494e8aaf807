"""rgf_liveview: a Foxglove-compatible live view of the graph (foxglove-sdk WebSocket server).

Forwards the graph's topics unchanged as ROS 2 CDR with their message definitions
(Foxglove decodes them natively): /rgf/pressure (throttled per cylinder), /rgf/realtime,
/rgf/estimate, /rgf/window, /diagnostics; and adds the JSON channels of
``liveview/payloads.py``: RGF per cycle, the estimate with its +/- 1 sigma band, a status
line. Messages are encoded only while a client is subscribed. The server listens on
127.0.0.1 by default (``host``); open it in Foxglove with "Open connection -> Foxglove
WebSocket" at the printed address and import config/liveview/rgf_liveview_layout.json.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.node import Node

from ..liveview import payloads as P
from ..record.msgdef import full_msg_definition
from .common import (DIAGNOSTICS, ESTIMATE, PRESSURE, REALTIME, TOPIC_TYPES, WINDOW, Diagnostics, NodeStartError,
                     RgfNodeMixin, data_qos, make_node_kwargs, msg_class, run_single_node)

FORWARDED = (PRESSURE, REALTIME, ESTIMATE, WINDOW, DIAGNOSTICS)


class LiveViewNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_liveview"
    DEFAULTS: dict[str, Any] = {
        "host": "127.0.0.1",             # listen address; loopback unless you mean to serve the cell network
        "port": 8765,                    # TCP port, 0 = any free port (printed)
        "port_fallback": True,           # port taken (another graph serves it): take any free port instead
        "pressure_max_rate_hz": 5.0,     # pressure traces forwarded per cylinder at most this often, Hz
        "diagnostics_period_s": 1.0,
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        try:
            import foxglove
        except ImportError as exc:
            raise NodeStartError(f"foxglove-sdk is not installed ({exc})")
        self.fx = foxglove.Context()
        self.server = self._start_server(foxglove, int(self.p["port"]))
        self.url = f"ws://{self.p['host']}:{self.server.port}"
        self.raw: dict[str, Any] = {}
        for topic in FORWARDED:
            t = TOPIC_TYPES[topic]
            schema = foxglove.Schema(name=t, encoding="ros2msg", data=full_msg_definition(t).encode())
            # the channel carries the graph's (fully-qualified) name: /rgf/pressure in the root namespace
            self.raw[topic] = foxglove.Channel(self.resolve_topic_name(topic), schema=schema,
                                               message_encoding="cdr", context=self.fx)
        self.json = {topic: foxglove.Channel(topic, schema=s, context=self.fx) for topic, s in P.SCHEMAS.items()}
        self.forwarded = 0
        self.last_cycle = 0
        self._last_trace: dict[int, float] = {}
        self._min_trace_s = 1.0 / max(float(self.p["pressure_max_rate_hz"]), 1e-6)
        from rclpy.serialization import deserialize_message

        self._decode = deserialize_message
        self._cls = {t: msg_class(TOPIC_TYPES[t]) for t in FORWARDED}
        for topic in FORWARDED:
            self.create_subscription(self._cls[topic], topic, lambda b, t=topic: self._on_raw(t, b),
                                     data_qos(50), raw=True)
        self.diag = Diagnostics(self, "liveview", self._collect, float(self.p["diagnostics_period_s"]))
        print(f"rgf_liveview: Foxglove live view at {self.url} (Foxglove: Open connection -> Foxglove WebSocket; "
              f"layout config/liveview/rgf_liveview_layout.json)", file=sys.stderr, flush=True)

    def _start_server(self, foxglove, port: int):
        try:
            return foxglove.start_server(name="rgf live view", host=str(self.p["host"]), port=port, context=self.fx)
        except Exception as exc:  # port taken, bad address
            if port != 0 and self.p["port_fallback"]:
                self.get_logger().warning(f"port {port} not available ({exc}); taking a free port")
                return self._start_server(foxglove, 0)
            raise NodeStartError(f"live view server on {self.p['host']}:{port} did not start: {exc}")

    def _on_raw(self, topic: str, data: bytes) -> None:
        ch = self.raw[topic]
        derived = topic in (REALTIME, ESTIMATE, DIAGNOSTICS)
        if not ch.has_sinks() and not (derived and any(c.has_sinks() for c in self.json.values())):
            return
        now = time.time_ns()
        if topic == PRESSURE:
            m = self._decode(data, self._cls[topic])
            self.last_cycle = max(self.last_cycle, int(m.cycle))
            t = time.monotonic()
            if t - self._last_trace.get(int(m.cylinder), -1e9) < self._min_trace_s:
                return
            self._last_trace[int(m.cylinder)] = t
        if ch.has_sinks():
            ch.log(bytes(data), log_time=now)
            self.forwarded += 1
        if derived:
            self._derive(topic, self._decode(data, self._cls[topic]), now)

    def _derive(self, topic: str, m, now: int) -> None:
        if topic == REALTIME:
            self.last_cycle = max(self.last_cycle, int(m.cycle))
            self.json[P.RGF_REALTIME].log(P.realtime_payload(m.cycle, m.rgf, m.in_range, m.valid), log_time=now)
        elif topic == ESTIMATE:
            self.json[P.RGF_ESTIMATE].log(P.estimate_payload(m.first_cycle, m.last_cycle, m.cylinder, m.rgf,
                                                             m.rgf_sigma, m.converged, m.status), log_time=now)
        else:
            for st in m.status:
                level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
                self.json[P.STATUS].log(P.status_payload(level, st.name, st.message, self.last_cycle), log_time=now)

    def close(self) -> None:
        srv = getattr(self, "server", None)
        if srv is not None:
            srv.stop()
            self.server = None

    def _collect(self):
        return Diagnostics.OK, f"serving {self.url}", {"url": self.url, "forwarded": self.forwarded}


def main(argv=None) -> int:
    return run_single_node(LiveViewNode, "liveview", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
