"""visway.vision."""
