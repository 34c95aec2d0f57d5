"""One self-contained HTML page: plotly.js inlined, figures, tables, a probe for tests.

The page never fetches anything: plotly.js (shipped inside the ``plotly`` Python package)
is inlined at the end of ``<body>`` as inert text (``<script type="text/plain">``) and run by
the finishing script when the first figure needs it, so its parse (1-2 s) comes after the
content is painted; data travel in ``<script type="application/json">`` blocks, and no
element has a ``src`` or ``href`` pointing elsewhere.

A small script in ``<head>`` records every uncaught error and every ``console.error`` call.
Figures inside a ``<details class="flexsim-group">`` are drawn when it is opened
(``#open-all`` in the address opens all); the others at load: once the content is painted,
first the set-ups a page's scripts put in ``flexsimProbe.after`` (the 3D view), then the
figures of the first screen, then the rest. Once those are drawn (the promises of
``Plotly.newPlot``) and plotly.js is ready, it writes into ``<body>`` the data attributes
``data-ready="1"``, ``data-plots`` (figures drawn), ``data-figures`` (figures in the page),
``data-plot-ranges`` (each drawn figure's lines' plotted y min and max,
``id:min,max|...;...``), ``data-errors`` (errors seen, the texts in ``#flexsim-errors``),
``data-resources`` (resource requests the browser made, from the Resource Timing API),
``data-first-ms`` (milliseconds from navigation start to the first screen drawn and painted:
the content, the 3D view and the figures near the top), ``data-load-ms`` (to everything
drawn), ``data-marks`` (the timeline, ``name=ms;...``: the navigation's response end, DOM
interactive and content loaded, the first paints, and the page's own ``performance.mark``
points: content parsed, the 3D view's set-up and drawing, plotly.js parsed, first screen
drawn) and whatever the page's own scripts add (the 3D view adds ``data-frames``). A
headless browser's ``--dump-dom`` shows them; ``tests/flexsim/report/test_report_browser.py``
and ``benchmarks/report.py`` read them.
"""

from __future__ import annotations

import base64
import html
import json
import logging
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from flexsim.errors import FlexsimError

log = logging.getLogger(__name__)

#: First bytes of every page written here: an existing file at the output must start so.
HTML_SIGNATURE = b"<!DOCTYPE html>"

_PROBE = """
window.flexsimProbe = {errors: [], pending: [], after: [], extra: {}, mark: function (name) {
  if (window.performance && performance.mark) { performance.mark(name); }
}};
window.addEventListener('error', function (e) {
  window.flexsimProbe.errors.push(String(e.message || e.type) + ' @' + (e.filename || '') + ':' + (e.lineno || ''));
}, true);
window.addEventListener('unhandledrejection', function (e) {
  window.flexsimProbe.errors.push('unhandled rejection: ' + String(e.reason));
});
(function () {
  var orig = console.error;
  console.error = function () {
    window.flexsimProbe.errors.push(Array.prototype.map.call(arguments, String).join(' '));
    return orig.apply(console, arguments);
  };
})();
"""

_FINISH = """
(function () {
  var probe = window.flexsimProbe;
  // where the time went: the navigation's milestones, the paints and the page's own marks [ms]
  function timeline() {
    var out = [], nav = (performance.getEntriesByType('navigation') || [])[0];
    if (nav) {
      out.push(['response end', nav.responseEnd], ['DOM interactive', nav.domInteractive],
               ['DOM content loaded', nav.domContentLoadedEventEnd]);
    }
    (performance.getEntriesByType('paint') || []).forEach(function (e) { out.push([e.name, e.startTime]); });
    (performance.getEntriesByType('mark') || []).forEach(function (e) { out.push([e.name, e.startTime]); });
    out.sort(function (a, b) { return a[1] - b[1]; });
    return out.map(function (e) { return e[0] + '=' + Math.round(e[1]); }).join(';');
  }
  var blocks = Array.prototype.slice.call(document.querySelectorAll('script.flexsim-figure'));
  var config = {responsive: true, displaylogo: false};
  var drawn = {};  // figure id -> promise of its drawing (each figure is drawn once)
  function target(block) { return document.getElementById(block.dataset.target); }
  // plotly.js (4.8 MB) travels as inert text and runs when the first figure needs it: its
  // parse (1-2 s) then follows the first paint instead of holding the whole page back
  var plotlyLoaded = null;
  function plotly() {
    if (!plotlyLoaded) {
      plotlyLoaded = new Promise(function (ok) { setTimeout(ok, 0); }).then(function () {
        var source = document.getElementById('flexsim-plotly-js');
        if (!window.Plotly && source) {
          var script = document.createElement('script');
          script.text = source.textContent;
          document.head.appendChild(script);
          probe.mark('plotly.js parsed');
        }
        if (!window.Plotly) { throw new Error('plotly.js did not load'); }
      });
    }
    return plotlyLoaded;
  }
  function draw(block) {
    var id = block.dataset.target;
    if (!drawn[id]) {
      drawn[id] = plotly().then(function () {
        var fig = JSON.parse(block.textContent);
        return Plotly.newPlot(target(block), fig.data, fig.layout || {}, config);
      });
    }
    return drawn[id];
  }
  // a group of figures folded away (<details class="flexsim-group">) is drawn when opened;
  // '#open-all' at the end of the address opens every group (tests, benchmarks)
  var groups = Array.prototype.slice.call(document.querySelectorAll('details.flexsim-group'));
  if (window.location.hash === '#open-all') { groups.forEach(function (g) { g.open = true; }); }
  groups.forEach(function (g) {
    g.addEventListener('toggle', function () {
      if (g.open) { blocks.filter(function (b) { return g.contains(target(b)); }).forEach(draw); }
    });
  });
  function folded(block) {
    var g = target(block).closest('details');
    return g !== null && !g.open;
  }
  var visible = blocks.filter(function (b) { return !folded(b); });
  // the content painted first, then the page's deferred set-ups (the 3D view), then the figures on
  // the first screen, then the other open figures one by one
  var first = visible.filter(function (b) { return target(b).getBoundingClientRect().top < window.innerHeight; });
  var later = visible.filter(function (b) { return first.indexOf(b) < 0; });
  function painted() {  // once the browser has painted the page (1 s at most; the first paint is buffered)
    return new Promise(function (ok) {
      if (!window.PerformanceObserver) { setTimeout(ok, 0); return; }
      new PerformanceObserver(function (list, observer) { observer.disconnect(); ok(); })
        .observe({type: 'paint', buffered: true});
      setTimeout(ok, 1000);
    });
  }
  var deferred = Promise.all(probe.pending).then(painted).then(function () {
    return Promise.all(probe.after.map(function (setUp) { return setUp(); }));
  });
  var shown = deferred.then(function () { return Promise.all(first.map(draw)); }).then(function () {
    probe.mark('first screen drawn');
    document.body.dataset.firstMs = String(Math.round(performance.now()));
  });
  var all = later.reduce(function (chain, block) {
    return chain.then(function () {
      return new Promise(function (ok) { setTimeout(ok, 0); }).then(function () { return draw(block); });
    });
  }, shown);
  // every drawn figure's y range per line, as plotted (after decimation): "id:min,max|min,max;..."
  function ranges() {
    return Object.keys(drawn).map(function (id) {
      var gd = document.getElementById(id);
      return id + ':' + (gd.calcdata || []).map(function (cd) {
        var lo = Infinity, hi = -Infinity;
        cd.forEach(function (p) { if (isFinite(p.y)) { lo = Math.min(lo, p.y); hi = Math.max(hi, p.y); } });
        return lo + ',' + hi;
      }).join('|');
    }).join(';');
  }
  all.then(function () {
    // plotly.js is ready when the page is, even if every figure is folded: opening one is then quick
    return Promise.all(Object.keys(drawn).map(function (id) { return drawn[id]; })
                       .concat(blocks.length ? [plotly()] : []));
  }).then(function () {
    var body = document.body;
    body.dataset.plots = String(Object.keys(drawn).length);
    body.dataset.figures = String(blocks.length);
    body.dataset.plotRanges = ranges();
    Object.keys(probe.extra).forEach(function (k) { body.dataset[k] = String(probe.extra[k]); });
    body.dataset.resources = String(performance.getEntriesByType('resource').length);
    body.dataset.errors = String(probe.errors.length);
    document.getElementById('flexsim-errors').textContent = probe.errors.join('\\n');
    body.dataset.loadMs = String(Math.round(performance.now()));
    body.dataset.marks = timeline();
    body.dataset.ready = '1';
  }, function (err) {
    probe.errors.push('figure failed: ' + String(err));
    document.body.dataset.errors = String(probe.errors.length);
    document.getElementById('flexsim-errors').textContent = probe.errors.join('\\n');
    document.body.dataset.ready = '1';
  });
})();
"""

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.2em 2em; color: #222; background: #fff; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1em; margin-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.4em 0 1em 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.failed { background: #fde2dd; border: 1px solid #d9534f; padding: 0.5em 1em; }
.note { color: #666; font-size: 0.85em; }
.controls { margin: 0.3em 0; } .controls > * { margin-right: 0.8em; vertical-align: middle; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 0.8em; }
#flexsim-errors { display: none; }
"""


def plotly_js() -> str:
    """The plotly.js bundle shipped inside the ``plotly`` package (about 4.8 MB).

    Raises
    ------
    FlexsimError
        If plotly is not installed (it is a dependency of flexsim; the rest of flexsim
        works without it).
    """
    try:
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise FlexsimError("HTML reports need the 'plotly' package (pip install plotly); "
                           "it ships the plotly.js the page inlines") from None
    return get_plotlyjs()


def esc(text: Any) -> str:
    """``text`` escaped for HTML."""
    return html.escape(str(text), quote=True)


def json_for_script(data: Any) -> str:
    """JSON safe to put inside ``<script type="application/json">``: every ``<`` written as
    ``\\u003c`` (JSON has ``<`` only inside strings), so no ``</script`` and no ``<!--`` (which
    would keep the script element open past its end) can appear in it, whatever the names."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def b64_array(array: np.ndarray, dtype: str = "float32") -> str:
    """A numeric array as base64 of its little-endian bytes (read in JS as a typed array)."""
    return base64.b64encode(np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
                            ).decode("ascii")


def typed(array: np.ndarray, dtype: str = "float32") -> dict[str, str]:
    """A numeric array in plotly.js's typed-array form ``{"dtype", "bdata"}`` (base64).

    Non-finite values become NaN (a gap in a line).
    """
    codes = {"float32": "f4", "float64": "f8", "int32": "i4", "uint32": "u4"}
    if dtype not in codes:
        raise FlexsimError(f"typed arrays of the page are {', '.join(codes)}, not {dtype}")
    array = np.asarray(array)
    if dtype.startswith("float"):
        array = np.where(np.isfinite(array), array, np.nan)  # plotly draws NaN as a gap, inf wrongly
    return {"dtype": codes[dtype], "bdata": b64_array(array, dtype)}


def figure_block(fig: dict[str, Any], div_id: str, height: int = 360) -> str:
    """A plotly figure as a ``<div>`` plus its JSON, drawn by the page's finishing script.

    Parameters
    ----------
    fig
        A dict with ``data`` (traces; arrays as :func:`typed`) and ``layout``, the
        structure of plotly.js's ``Plotly.newPlot``.
    div_id
        Id of the figure's ``<div>`` (unique in the page).
    height
        Height [px] of the ``<div>``.
    """
    text = json_for_script(fig)
    return (f'<div id="{esc(div_id)}" class="flexsim-plot" style="height:{int(height)}px"></div>\n'
            f'<script type="application/json" class="flexsim-figure" data-target="{esc(div_id)}">'
            f"{text}</script>\n")


def table(rows: Iterable[Sequence[Any]], headers: Sequence[str] = (), numeric: Sequence[bool] = ()) -> str:
    """An HTML table (no header row without ``headers``); ``numeric`` columns are right-aligned."""
    rows = [list(r) for r in rows]
    width = max([len(headers)] + [len(r) for r in rows])
    numeric = list(numeric) + [False] * (width - len(numeric))
    out = ["<table>"]
    if headers:
        out.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in headers) + "</tr>")
    for row in rows:
        out.append("<tr>" + "".join(f'<td class="num">{esc(c)}</td>' if numeric[i] else f"<td>{esc(c)}</td>"
                                    for i, c in enumerate(row)) + "</tr>")
    out.append("</table>")
    return "\n".join(out) + "\n"


def page(title: str, body: str, scripts: Sequence[str] = (), *, with_plotly: bool = True) -> str:
    """The whole page: probe, style, ``body``, plotly.js (as inert text, run by the finishing
    script when the first figure is drawn) and the finishing script.

    Parameters
    ----------
    title
        The page title (``<title>`` and nothing else).
    body
        HTML of the content (figures from :func:`figure_block`, tables, text).
    scripts
        Further inline scripts, run after the content is parsed and before the figures are
        drawn (the 3D viewer).
    with_plotly
        Carry plotly.js (False: a page without figures, such as a benchmark's control page).
    """
    parts = [
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">",
        f"<title>{esc(title)}</title>",
        f"<style>{_STYLE}</style>",
        f"<script>{_PROBE}</script>",
        "</head><body>",
        body,
        '<pre id="flexsim-errors"></pre>',
        "<script>window.flexsimProbe.mark('content parsed');</script>",
    ]
    parts += [f"<script>{s}</script>" for s in scripts]
    if with_plotly:
        parts.append(f'<script type="text/plain" id="flexsim-plotly-js">{plotly_js()}</script>')
    parts.append(f"<script>{_FINISH}</script>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def check_html_output(path: str | Path, inputs=()) -> Path:
    """The output rule for a page: ends in ``.html``, is no input, an existing file there is a page
    (``fembs_py.sid.io.check_output_path`` through :func:`flexsim.results.check_output_path`)."""
    from flexsim.results import check_output_path

    return check_output_path(path, "HTML report (.html)", inputs=inputs, suffixes=(".html", ".htm"),
                             signature=HTML_SIGNATURE, make_parents=True)


def write_page(path: str | Path, text: str) -> Path:
    """Write a page atomically (temporary name beside it, then rename)."""
    from fembs_py.files import atomic_output

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, suffix=".html") as tmp:
        tmp.write_text(text, encoding="utf-8")
    log.info("wrote %s (%.1f MB)", path, path.stat().st_size / 1e6)
    return path
