"""Analysis model: boundary particles (nearest point, normal, body id), water, writers."""
