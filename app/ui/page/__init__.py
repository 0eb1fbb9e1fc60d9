"""The operator's page: the safety bar, the camera view and HUD, the controls, the record and
scene panels and the 3-D scene, each viewer's own parts (``viewers``) and the page as laid
out (``operator_page``)."""
