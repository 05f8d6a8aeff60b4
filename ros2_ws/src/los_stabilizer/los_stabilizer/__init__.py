"""los_stabilizer package."""
