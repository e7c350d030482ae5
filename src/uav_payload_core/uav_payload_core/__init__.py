"""The ROS-free core of uav-payload: state layout, model, checks, parameter declarations, config,
command conversion, scenarios, the interface contract and the bag format (read and write)."""
