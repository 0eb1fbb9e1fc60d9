"""app.perception."""
