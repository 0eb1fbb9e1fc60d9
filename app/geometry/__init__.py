"""app.geometry."""
