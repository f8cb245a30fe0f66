"""Meshcat windows: the scene kept in this process (static HTML, no server), or a live server.

meshcat 0.3.2 builds its static HTML in the server process: the server keeps
every scene command in a ``SceneTree`` and, asked for the scene, inlines its
three.js viewer and replays the commands. :class:`InProcessWindow` does the
same in this process, so a real ``meshcat.Visualizer`` (and Pinocchio's
``MeshcatVisualizer`` on top of it) writes into it without any server, socket
or browser. :func:`live_viewer` starts a real meshcat server and stops its
process when done (meshcat 0.3.2's ``Visualizer.close()`` is broken).

This module is why the project pins ``meshcat>=0.3.2,<0.4``: it copies
meshcat 0.3.2's scene page (``_PAGE``, verbatim from ``zmqserver.py``) and
uses its server internals (``SceneTree``, ``find_node``, ``walk``,
``create_command``, ``VIEWER_ROOT``) and its ``ViewerWindow.server_proc``.
A test compares the in-process page with the server's, byte for byte.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

from statics.exceptions import InvalidValueError

# The page meshcat 0.3.2's server returns for "get_scene" (zmqserver.py), verbatim.
_PAGE = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """  # noqa: E501


class _Command(Protocol):
    def lower(self) -> dict[str, Any]: ...


class InProcessWindow:
    """Stand-in for meshcat's ``ViewerWindow`` that keeps the scene in this process.

    ``send`` applies a command to a meshcat ``SceneTree`` (:attr:`tree`)
    exactly as meshcat 0.3.2's server does; ``get_scene`` returns the page the
    server would return, so
    ``meshcat.Visualizer(window=InProcessWindow()).static_html()`` works
    without a server.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command: _Command) -> None:
        """Record one meshcat command (anything with a ``lower()`` giving its message).

        Raises:
            InvalidValueError: a command type meshcat's scene tree does not know.
        """
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        kind = data["type"]
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":  # the last value of each property is the one that counts
            node.properties = [
                p for p in node.properties if umsgpack.unpackb(p)["property"] != data["property"]
            ]
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise InvalidValueError("command type", kind, "a meshcat scene command")

    def get_scene(self) -> str:
        """The self-contained page (three.js inlined, scene replayed from data URLs)."""
        commands = []
        for node in walk(self.tree):
            parts = [node.object, *node.properties, node.transform, node.animation]
            commands += [create_command(p) for p in parts if p is not None]
        mainminjs = Path(VIEWER_ROOT, "main.min.js").read_text()
        return _PAGE.format(mainminjs=mainminjs, commands="".join(commands))


@contextmanager
def live_viewer() -> Iterator[meshcat.Visualizer]:
    """A ``meshcat.Visualizer`` on a new meshcat server; the server process stops on exit.

    The server listens on free local ports of 127.0.0.1 only
    (``viewer.url()`` says where). On leaving the block, normally or by an
    exception (Ctrl-C included), the server process is terminated and waited
    for, since meshcat 0.3.2's ``Visualizer.close()`` is broken.
    """
    viewer = meshcat.Visualizer()
    try:
        yield viewer
    finally:
        viewer.window.server_proc.terminate()
        viewer.window.server_proc.wait()
