"""Bringing the live suite up: the launch file, the project launcher, the recorder node and the demo."""
