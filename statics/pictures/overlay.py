"""HTML overlays of a static scene page: the legend and the contact labels.

meshcat 0.3.2 draws no text and has no overlay API, so both are plain HTML
added to the saved page: the legend a fixed block in the top-left corner,
each label a box that a small script keeps next to the projection of its
scene node (``labels/<name>``) whatever the view. The overlay CSS also hides
meshcat's "Open Controls" bar. Live viewers show the 3-D scene without them.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence

from statics.pictures.colors import Color, as_rgb, hex_code

_SWATCH = (
    '<span style="display:inline-block;width:28px;height:14px;margin-right:6px;'
    'vertical-align:middle;border:1px solid #888;background:{}"></span>'
)


def legend_html(
    entries: Sequence[tuple[str, Color | str]], title: str = "", notes: Sequence[str] = ()
) -> str:
    """The legend block: a bold ``title``, a swatch and a label per entry, then ``notes``.

    A swatch is an RGB colour, or a CSS background (e.g. a
    ``linear-gradient``). All text is HTML-escaped.
    """
    rows = "".join(
        "<div>"
        + _SWATCH.format(c if isinstance(c, str) else f"#{hex_code(as_rgb('color', c)):06x}")
        + f"{html.escape(label)}</div>"
        for label, c in entries
    )
    rows += "".join(f'<div class="note">{html.escape(n)}</div>' for n in notes)
    head = f"<div><b>{html.escape(title)}</b></div>" if title else ""
    return f'<div id="legend">{head}{rows}</div>'


def with_overlays(page: str, legend: str, labels: Mapping[str, tuple[str, str]]) -> str:
    """``page`` (a meshcat static page) with the overlay CSS, ``legend`` and ``labels``.

    ``labels`` maps a label's scene-node name to its text and its extra CSS
    class (``"warning"``, ``"unloaded"``, ``"extent"``, ``"margin"`` or ``""``); ``legend`` is
    :func:`legend_html`'s block, or ``""`` for none. They go before the
    page's last ``</body>``.
    """
    body, end = page.rsplit("</body>", 1)
    boxes = "".join(
        f'<div class="label {html.escape(kind)}" data-node="{html.escape(name)}">'
        f"{html.escape(text)}</div>"
        for name, (text, kind) in labels.items()
    )
    return body + _OVERLAY_CSS + legend + boxes + _LABEL_SCRIPT + "</body>" + end


_OVERLAY_CSS = """<style>
body { overflow: hidden; }
.dg { display: none !important; }
#legend { position: absolute; left: 12px; top: 12px; padding: 8px 10px; max-width: 520px;
  background: rgba(255,255,255,0.9); border: 1px solid #999; border-radius: 4px;
  font: 13px sans-serif; line-height: 19px; }
#legend .note { color: #333; font-size: 12px; line-height: 16px; margin-top: 2px; }
.label { position: absolute; display: none; transform: translate(10px, -50%);
  padding: 1px 5px; white-space: nowrap; pointer-events: none;
  background: rgb(255,250,205); border: 2px solid rgb(60,60,60); border-radius: 3px;
  font: bold 13px sans-serif; color: #000; }
.label.unloaded { border-style: dashed; border-color: rgb(128,128,128); }
.label.warning { border-color: rgb(255,120,0); }
.label.extent { border-color: rgb(0,110,80); font-weight: normal; font-size: 12px; }
.label.margin { border-color: rgb(0,110,80); }
</style>
"""

# Keeps each label next to the projection of its scene node, whatever the view.
_LABEL_SCRIPT = """<script>
(function () {
  var labels = Array.prototype.slice.call(document.querySelectorAll(".label"));
  var pane = document.getElementById("meshcat-pane");
  function place() {
    var camera = viewer.camera, point = camera.position.clone();
    labels.forEach(function (label) {
      // A name "a/b" is the node labels/a/b (meshcat splits paths at "/").
      var path = ["meshcat", "labels"].concat(label.dataset.node.split("/"));
      var node = viewer.scene_tree.find(path).object;
      node.getWorldPosition(point);
      point.project(camera);
      label.style.left = ((point.x + 1) / 2 * pane.clientWidth) + "px";
      // Right of the point, or left of it in the right third of the view.
      label.style.transform = point.x > 0.33 ? "translate(calc(-100% - 10px), -50%)" : "";
      label.style.top = ((1 - point.y) / 2 * pane.clientHeight) + "px";
      label.style.display = Math.abs(point.z) < 1 ? "block" : "none";
    });
    requestAnimationFrame(place);
  }
  requestAnimationFrame(place);
})();
</script>
"""
