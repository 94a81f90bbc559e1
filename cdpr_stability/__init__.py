"""cdpr_stability: online stability-domain monitoring for a 3-cable planar CDPR.

Layers (imports point one way, nothing below ``nodes`` imports rclpy):
``model`` (physics, controllers) -> ``continuation`` (generic, knows no robot) ->
``domain`` (CDPR stability domain and margin) -> ``nodes`` (thin rclpy adapters) -> ``bag`` (MCAP I/O).
"""

__version__ = "0.2.0"
