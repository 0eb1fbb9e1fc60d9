"""app.sources."""
