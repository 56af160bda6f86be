"""The HTML of a 3D view (:mod:`planner.view.scene`): vendored three.js, the page script, the data.

Everything is inlined, so the file works offline and alone. three.js ships only ES-module
builds (``three.core.min.js`` and ``three.module.min.js``, which imports the first), so
both are stored as inert text; a small classic script turns them into blob URLs, maps the
bare specifier ``three`` to them with an import map and starts the page script
(``planner/view/assets/viewer.js``) as a module. Errors of any script are written into the page
(``#errors`` and ``data-errors`` on ``<body>``), so a headless browser's ``--dump-dom``
shows them; ``data-ready`` is set after the first frame is drawn.
"""

from __future__ import annotations

import html
import json
import re
from functools import cache
from pathlib import Path

from planner.errors import PlannerError

ASSETS = Path(__file__).resolve().parent / "assets"
THREE_VERSION = "0.185.0"
THREE_FILES = ("three.core.min.js", "three.module.min.js")
_CORE_IMPORT = '"./three.core.min.js"'  # how three.module.min.js names its sibling

_ERRORS = """<script>
(function () {
  var count = 0;
  function show(text) {
    count += 1;
    document.documentElement.setAttribute('data-errors', String(count));
    var box = document.getElementById('errors');
    if (box) { box.hidden = false; box.textContent += text + '\\n'; } else { window.__earlyErrors = (window.__earlyErrors || []).concat([text]); }
  }
  window.__showError = show;
  window.addEventListener('error', function (e) { show('error: ' + (e.message || e.type) + (e.filename ? ' (' + e.filename + ':' + e.lineno + ')' : '')); });
  window.addEventListener('unhandledrejection', function (e) { show('unhandled rejection: ' + (e.reason && e.reason.stack || e.reason)); });
  var original = console.error;
  console.error = function () { show('console.error: ' + Array.prototype.join.call(arguments, ' ')); original.apply(console, arguments); };
})();
</script>"""

_LOADER = """<script>
(function () {
  function text(id) { return document.getElementById(id).textContent; }
  function url(code) { return URL.createObjectURL(new Blob([code], {type: 'text/javascript'})); }
  var core = url(text('three-core'));
  var three = url(text('three-module').split(%(core_import)s).join(JSON.stringify(core)));
  var map = document.createElement('script');
  map.type = 'importmap';
  map.textContent = JSON.stringify({imports: {three: three}});
  document.head.appendChild(map);
  var app = document.createElement('script');
  app.type = 'module';
  app.textContent = text('viewer-app');
  document.body.appendChild(app);
})();
</script>"""


@cache
def asset(name: str) -> str:
    """Text of a file under ``planner/view/assets/``, checked to be safe inside a ``<script>`` element.

    Raises
    ------
    PlannerError
        The file is missing (a broken install) or holds ``</script`` or ``<!--``.
    """
    path = ASSETS / name
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlannerError(f"{path}: viewer asset missing ({exc.strerror}); reinstall the package") from None
    if re.search(r"</script|<!--", text, flags=re.IGNORECASE):
        raise PlannerError(f"{path}: holds '</script' or '<!--', cannot be inlined")
    return text


def _inert(element_id: str, text: str, kind: str = "text/plain") -> str:
    return f'<script type="{kind}" id="{element_id}">{text}</script>'


def page_html(data: dict) -> str:
    """The whole HTML page of a view: CSS, markup skeleton, data (JSON), three.js and the page script.

    Parameters
    ----------
    data : dict
        From :func:`planner.view.scene.view_data`.

    Returns
    -------
    str
    """
    if _CORE_IMPORT not in asset(THREE_FILES[1]):
        raise PlannerError(f"{ASSETS / THREE_FILES[1]}: does not import {_CORE_IMPORT}; not three.js {THREE_VERSION}?")
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    title = html.escape(str(data.get("title", "maneuver")))
    return "\n".join(
        [
            "<!DOCTYPE html>",
            "<html lang='en'><head><meta charset='utf-8'>",
            "<meta name='viewport' content='width=device-width, initial-scale=1'>",
            f"<title>{title}</title>",
            _ERRORS,
            f"<style>{asset('viewer.css')}</style>",
            "</head><body>",
            f"<header><h1>{title}</h1><p id='subtitle'></p></header>",
            "<main id='views'><canvas id='gl'></canvas></main>",
            "<section id='controls'></section>",
            "<pre id='errors' hidden></pre>",
            f"<footer>three.js r{THREE_VERSION.split('.')[1]} (MIT licence, inlined); drag: rotate, wheel: zoom, "
            "URL <code>#t=SECONDS</code>: show that time, paused.</footer>",
            _inert("view-data", payload, "application/json"),
            _inert("three-core", asset(THREE_FILES[0])),
            _inert("three-module", asset(THREE_FILES[1])),
            _inert("viewer-app", asset("viewer.js")),
            _LOADER % {"core_import": json.dumps(_CORE_IMPORT)},
            "</body></html>",
        ]
    )
