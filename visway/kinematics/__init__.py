"""visway.kinematics."""
