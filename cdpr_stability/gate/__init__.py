"""Reference gate: the monitor's decision policy on reference requests (pure Python, no rclpy)."""

from .reference_gate import FALLBACKS, Decision, DomainView, GatePolicy, Reason, ReferenceGate

__all__ = ["FALLBACKS", "Decision", "DomainView", "GatePolicy", "Reason", "ReferenceGate"]
