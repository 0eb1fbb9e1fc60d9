"""The page's boot script: how the browser draws the 3-D view, decided before viser's
bundle creates it.

A browser that draws WebGL in software (SwiftShader, llvmpipe: no GPU, a VM, a remote
desktop) spends most of a 3-D frame on pixels: multisampled antialiasing multiplies the
fragments it shades, and the canvas has as many pixels as the screen. Both are fixed when
the canvas is created, so the page's own probe (``app.ui.page.scene_quality``), which runs
after, cannot change them. This script is put at the start of the page's ``<head>``
(``app.security.viser_guard.start_viser``'s ``page_head``) and runs before the bundle: on
the light scene (``--scene-quality light``, or ``auto`` with a software renderer) it turns
off antialiasing for the page's WebGL contexts and asks viser for a fixed pixel ratio of
:data:`LIGHT_PIXEL_RATIO` (viser's own ``fixedDpr`` URL parameter, added to the address
without reloading; one the user wrote in the address is kept). ``--scene-quality full``
changes nothing. The script holds no value from a request: it is the same text for every
viewer.
"""

from __future__ import annotations

import json

from app.config import SCENE_QUALITIES
from app.errors import ConfigError, choices_message
from app.ui.page.scene_quality import SOFTWARE_RENDERERS

LIGHT_PIXEL_RATIO = 0.5
"""Canvas pixels per CSS pixel of the 3-D view on the light scene (viser's ``fixedDpr``)."""

_BOOT_JS = """(function (setting, words, ratio) {
  var renderer = 'unknown';
  try {
    var gl = document.createElement('canvas').getContext('webgl');
    if (gl) {
      var info = gl.getExtension('WEBGL_debug_renderer_info');
      renderer = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      var lose = gl.getExtension('WEBGL_lose_context');
      if (lose) lose.loseContext();
    }
  } catch (e) { renderer = 'unknown'; }
  var name = renderer.toLowerCase();
  var software = words.some(function (word) { return name.indexOf(word) >= 0; });
  var light = setting === 'light' || (setting === 'auto' && software);
  window.__hfBoot = {renderer: renderer, light: light};
  if (!light) return;
  var getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (String(type).indexOf('webgl') >= 0) {
      attributes = Object.assign({}, attributes || {}, {antialias: false});
    }
    return getContext.call(this, type, attributes);
  };
  var url = new URL(window.location.href);
  if (!url.searchParams.has('fixedDpr')) {
    url.searchParams.set('fixedDpr', String(ratio));
    window.history.replaceState(window.history.state, '', url.href);
  }
})(%s, %s, %s);"""


def boot_html(setting: str) -> str:
    """The ``<script>`` element for ``--scene-quality`` ``setting``
    (``app.config.SCENE_QUALITIES``); empty for ``full``, which changes nothing."""
    if setting not in SCENE_QUALITIES:
        raise ConfigError(choices_message("--scene-quality", setting, SCENE_QUALITIES))
    if setting == "full":
        return ""
    script = _BOOT_JS % (json.dumps(setting), json.dumps(list(SOFTWARE_RENDERERS)),
                         json.dumps(LIGHT_PIXEL_RATIO))
    return f"<script>{script}</script>"
