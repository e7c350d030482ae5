"""Bringup of the uav-payload suite: recorder node, launch file, project launcher, demo."""
