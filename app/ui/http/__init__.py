"""The HTTP API on its own port beside viser: the request checks every handler runs
(``handler``), the server and its routes (``server``), ``/api/record`` and
``/api/preview.jpg``."""
