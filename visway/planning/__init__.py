"""visway.planning."""
