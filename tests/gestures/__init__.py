"""Tests of app.gestures."""
