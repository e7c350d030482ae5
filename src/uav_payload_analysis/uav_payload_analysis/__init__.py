"""Offline analysis of recorded uav-payload runs: metrics, figures, animation, report, comparison."""
