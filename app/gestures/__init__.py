"""app.gestures."""
