"""marine_sim."""
