"""H-infinity Kalman filter of the UAV with a suspended payload (seed paper, section 6): the filter, its
sequencing (EstimatorLoop) and the estimator node."""
