"""trailtrack: blind swimmers that follow hydrodynamic trails to their source."""
