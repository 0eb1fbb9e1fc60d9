"""The web app's defences, one concept per module: which Host names and Origins are
served (``hosts``, ``origins``), the per-launch key of a non-loopback bind (``launch_key``),
the size check of pushed images (``image_header``), the handshake hook on viser's
websocket server (``viser_guard``) and the one rule of who may do what (``gate``)."""
