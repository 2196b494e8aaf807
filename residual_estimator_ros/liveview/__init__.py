"""Live view of the graph for a test-cell engineer (Foxglove-compatible WebSocket stream).

Pure part (no rclpy): the JSON channels' schemas and payloads (``payloads``) and the
shipped Foxglove layout (``layout``). The server node is ``nodes/liveview_node.py``.
"""
