"""The viewer's page: one self-contained HTML file (no network at view time).

three.js (:data:`THREE_VERSION`, from the npm registry, MIT licence in data/LICENSE-three.txt)
and the addons it needs (:data:`ADDONS`: OrbitControls and the wide lines) are bundled as package data and inlined into the page as ``data:`` URLs of
an import map; the scene (:func:`egg.view.scene.build_scene`) is inlined as JSON; the viewer's
own code is data/viewer.js, the page's frame data/viewer.html.
"""

from __future__ import annotations

import base64
import html
import json
from importlib import resources

#: the bundled three.js release (npm ``three@0.170.0``: build/three.module.min.js and the
#: :data:`ADDONS` of examples/jsm/, unchanged)
THREE_VERSION = "0.170.0"
DATA = "egg.view"
#: the three.js addons the page uses (examples/jsm/..., kept in egg/view/data/ under their file names)
ADDONS = ("controls/OrbitControls.js", "lines/Line2.js", "lines/LineGeometry.js", "lines/LineMaterial.js",
          "lines/LineSegments2.js", "lines/LineSegmentsGeometry.js")
#: what every page of the viewer holds (how ``egg view`` knows a page it may replace)
MARK = 'id="egg-scene"'


def bare_imports(source: str) -> str:
    """An addon's relative imports (``'../lines/X.js'``) as the import map's bare names
    (``'three/addons/lines/X.js'``): a module in a ``data:`` URL has no base to resolve them."""
    return source.replace("from '../", "from 'three/addons/")


def asset(name: str) -> str:
    """The text of a bundled file of egg/view/data/."""
    return resources.files(DATA).joinpath("data", name).read_text(encoding="utf-8")


def data_url(source: str) -> str:
    """A JavaScript module as a base64 ``data:`` URL."""
    return "data:text/javascript;base64," + base64.b64encode(source.encode("utf-8")).decode("ascii")


def script_json(value) -> str:
    """JSON safe inside a <script> element (no ``</script>``, no ``<!--``)."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def page_html(scene: dict) -> str:
    """The whole page for ``scene`` (a dict from :func:`egg.view.scene.build_scene`)."""
    imports = {"imports": {"three": data_url(asset("three.module.min.js")),
                           **{f"three/addons/{path}": data_url(bare_imports(asset(path.split("/")[-1])))
                              for path in ADDONS}}}
    parts = {"@TITLE@": html.escape(scene.get("title", "EGG project")), "@THREE_VERSION@": THREE_VERSION,
             "@SCENE@": script_json(scene), "@IMPORTMAP@": script_json(imports),
             "@VIEWER@": asset("viewer.js"), "@THREE_LICENSE@": asset("LICENSE-three.txt").replace("--", "- -")}
    page = asset("viewer.html")
    for key, value in parts.items():
        page = page.replace(key, value)
    return page
