"""ROS-side support shared by the nodes of uav-payload (node base class, messages, diagnostics)."""
