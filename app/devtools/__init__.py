"""Tools for the people changing the code (``python -m app.devtools.layers``); nothing at run
time imports this package."""
