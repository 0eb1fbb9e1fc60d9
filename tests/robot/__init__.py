"""Tests of app.robot."""
