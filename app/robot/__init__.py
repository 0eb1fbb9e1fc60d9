"""app.robot."""
