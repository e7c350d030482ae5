"""The plant simulator of the UAV with a suspended payload: the simulated plant (true state, disturbances,
sensors) and the simulator node."""
