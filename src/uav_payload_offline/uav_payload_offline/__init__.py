"""Offline studies of uav-payload without middleware: the closed loop, the uav_payload_offline command
and the controller comparison (make compare)."""
