"""app.robot.bridges."""
