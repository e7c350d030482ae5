"""Plant model, simulator node and offline closed loop of the UAV with a suspended payload."""
