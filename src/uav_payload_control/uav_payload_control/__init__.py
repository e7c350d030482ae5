"""Nonlinear H-infinity controller of the UAV with a suspended payload (seed paper, sections 4-5)."""
