"""The web app's defences, one concept per module (docs/architecture.md, "app.security"):
which ``Host`` names and ``Origin`` s are served (``hosts``, ``origins``), the per-launch
key of a bind other than 127.0.0.1 (``launch_key``), the one decision built from them
(``policy``) and its hooks on viser's server (``viser_guard``) and the API's handlers
(``tornado_guard``); who may do what (``gate``) and its filter on viser's messages
(``viser_gate``); the size check of pushed images (``image_header``), strict JSON bodies
(``json_body``) and well-formed secrets (``tokens``); the bounds of what one client may
make the servers hold (``limits``) and the e-stop port's server, a process of its own
(``estop_server``)."""
