"""Control laws of the UAV with a suspended payload: the nonlinear H-infinity controller of the seed paper
(sections 4-5), the LQR and NMPC baselines, and the controller node."""
