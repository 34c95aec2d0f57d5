"""The page's 3D viewer: the mechanism drawn by the page's own script, on a 2D canvas.

:func:`scene_section` writes the view's HTML (controls, the ``#flexsim-scene`` frame, the
scene's JSON); ``VIEWER_JS`` draws it. After the page's first screen is painted (it registers
its set-up in the probe's ``after`` list, :mod:`flexsim.report.page`) the script reads the JSON
of ``#flexsim-scene-data`` (:func:`flexsim.report.scene3d.scene_payload`) and, for the frame
shown, evaluates ``x_i = r + R (c_i + K sum_k modes[k, i] q_k)`` (the kinematics of
:mod:`flexsim.animation.scene`) per vertex, projects it with an orthographic camera orbiting the
scene's centre and rasterizes every triangle with a depth buffer into a canvas image (flat,
two-sided shading; 2 x 2 samples per pixel at rest, one while playing or dragging). It needs no
WebGL: plotly.js's ``mesh3d`` took 1.1-1.5 s to draw its first picture in a browser without a
GPU (Chromium's software WebGL), this script 0.1-0.3 s, and a frame of playback about 11 ms
(the engine's 6,848 triangles; ``benchmarks/report.py``).

Controls: play/pause, a time slider, the deformation scale K (number field; 0 shows the rigid
motion alone), the frames advanced per step of the playback, a legend whose boxes hide and show
bodies, the body's name under the pointer; drag rotates, shift- or right-drag pans, the wheel
zooms about the pointer, a double click resets the camera. A triad shows the world axes and a
bar the length scale [m].

When drawn it reports the number of frames to the page's probe (``<body data-frames>``), the
world position of each body's middle vertex at the last frame (``data-last-vertices``: the check
of this script's kinematics in ``tests/flexsim/report/test_report_browser.py``) and the view's
rectangle (``data-scene-rect``), and exposes ``window.flexsimScene``: ``frames``,
``setFrame(i)``, ``setScale(K)``, ``setView(azimuth, elevation)`` [rad] (the camera; 0, 0 looks
along the first horizontal axis: world -x for up = z, -z for up = y), ``project(x, y, z)`` (a
world point [m] to canvas pixels [CSS px]), ``bodyAt(px, py)`` (the name of the body drawn
there, or null) and ``drawFrame(i, moving)`` (draws frame i now; the milliseconds it took).
"""

from __future__ import annotations

from .page import esc, json_for_script
from .scene3d import ScenePayload


def scene_section(payload: ScenePayload) -> str:
    """The HTML of the 3D view: its controls, the frame ``VIEWER_JS`` draws in, a note on the
    frames and surfaces, and the scene's arrays as JSON."""
    resampled = (f"{payload.n_frames} frames: one every {payload.stride} of {payload.n_recorded} samples"
                 if payload.stride > 1 else f"{payload.n_frames} frames (every sample)")
    sources = ", ".join(f"{b['name']}: {b['source']}" for b in payload.data["bodies"])
    return (
        '<div class="controls"><button id="flexsim-play">Play</button>'
        '<input id="flexsim-time" type="range" min="0" max="0" value="0" step="1" style="width:50%">'
        '<span id="flexsim-time-label"></span>'
        '<label>frames per step <input id="flexsim-step" type="number" min="1" step="1" '
        'style="width:4em"></label>'
        '<label>deformation scale <input id="flexsim-scale" type="number" min="0" step="any" '
        'style="width:6em"></label></div>'
        '<div id="flexsim-scene" style="height:560px;border:1px solid #ddd">'
        '<p class="note">The 3D view is set up once the page has opened.</p></div>'
        f'<p class="note">{esc(resampled)}; surfaces: {esc(sources)} (surface = exact mode shapes of the '
        'SID mesh, kelvinlet = interpolated from the SID nodes, as <code>flexsim animate</code>). The '
        'deformation scale multiplies the elastic displacement only.</p>'
        f'<script type="application/json" id="flexsim-scene-data">{json_for_script(payload.data)}</script>')


VIEWER_JS = r"""
(function () {
  var holder = document.getElementById('flexsim-scene-data');
  var div = document.getElementById('flexsim-scene');
  if (!holder || !div) { return; }
  // set up after the first screen is painted (the page's finishing script calls it)
  window.flexsimProbe.after.push(setUp);
  function setUp() {
    window.flexsimProbe.mark('3D set-up start');
    var D = JSON.parse(holder.textContent);
    function bytes(s) {
      var b = atob(s), u = new Uint8Array(b.length);
      for (var i = 0; i < b.length; i++) { u[i] = b.charCodeAt(i); }
      return u.buffer;
    }
    function f32(s) { return new Float32Array(bytes(s)); }
    function u32(s) { return new Uint32Array(bytes(s)); }
    var time = f32(D.time), nf = time.length, K = D.scale, frame = 0;
    if (!nf) { div.textContent = 'No frames to show.'; return Promise.resolve(); }
    var bodies = D.bodies.map(function (b) {
      var rgb = (b.color.match(/[\d.]+/g) || [128, 128, 128]).slice(0, 3).map(Number);
      return {name: b.name, source: b.source, color: b.color, rgb: rgb, n: b.n, nq: b.nq, c: f32(b.points),
              modes: f32(b.modes), r: f32(b.position), R: f32(b.rotation), q: f32(b.q), tri: u32(b.triangles),
              shown: true};
    });
    // world position of every vertex of body b at frame f: x = r + R (c + K sum_k modes_k q_k)
    function vertices(b, f) {
      var n = b.n, nq = b.nq, c = b.c, modes = b.modes;
      var x = new Float32Array(n), y = new Float32Array(n), z = new Float32Array(n);
      var R = b.R.subarray(9 * f, 9 * f + 9), r = b.r.subarray(3 * f, 3 * f + 3);
      var q = b.q.subarray(nq * f, nq * f + nq);
      for (var p = 0; p < n; p++) {
        var u0 = c[3 * p], u1 = c[3 * p + 1], u2 = c[3 * p + 2];
        for (var k = 0; k < nq; k++) {
          var w = K * q[k], o = 3 * (k * n + p);
          u0 += w * modes[o]; u1 += w * modes[o + 1]; u2 += w * modes[o + 2];
        }
        x[p] = r[0] + R[0] * u0 + R[1] * u1 + R[2] * u2;
        y[p] = r[1] + R[3] * u0 + R[4] * u1 + R[5] * u2;
        z[p] = r[2] + R[6] * u0 + R[7] * u1 + R[8] * u2;
      }
      return [x, y, z];
    }

    // --- the view: an orthographic camera orbiting the scene's centre (canvas 2D, painter's
    // algorithm: no WebGL, so a browser without a GPU draws it as fast as one with)
    div.textContent = '';
    div.style.position = 'relative';
    div.style.overflow = 'hidden';
    var canvas = document.createElement('canvas');
    canvas.style.cssText = 'display:block;width:100%;height:100%;cursor:grab;touch-action:none';
    canvas.setAttribute('aria-label', '3D view of the mechanism');
    div.appendChild(canvas);
    var ctx = canvas.getContext('2d');
    var legend = document.createElement('div');
    legend.style.cssText = 'position:absolute;left:8px;top:6px;font:12px sans-serif;background:rgba(255,255,255,0.8);padding:2px 6px';
    bodies.forEach(function (b) {
      var row = document.createElement('label');
      row.style.cssText = 'display:block;cursor:pointer;white-space:nowrap';
      var box = document.createElement('input');
      box.type = 'checkbox'; box.checked = true;
      box.addEventListener('change', function () { b.shown = box.checked; requestDraw(); });
      var swatch = document.createElement('span');
      swatch.style.cssText = 'display:inline-block;width:14px;height:10px;margin:0 4px;background:' + b.color;
      row.appendChild(box); row.appendChild(swatch);
      row.appendChild(document.createTextNode(b.name + (b.nq ? ' (' + b.source + ', ' + b.nq + ' modes)' : '')));
      legend.appendChild(row);
    });
    div.appendChild(legend);
    var hint = document.createElement('div');
    hint.style.cssText = 'position:absolute;right:8px;top:6px;font:11px sans-serif;color:#777;pointer-events:none';
    hint.textContent = 'drag: rotate \u00b7 shift-drag or right-drag: pan \u00b7 wheel: zoom \u00b7 double-click: reset';
    div.appendChild(hint);
    var tip = document.createElement('div');
    tip.style.cssText = 'position:absolute;display:none;font:12px sans-serif;background:#fff;border:1px solid #999;padding:1px 4px;pointer-events:none';
    div.appendChild(tip);

    // (a, b, c): two horizontal world axes and the up axis, right-handed
    var upZ = D.up === 'z';
    var basis = upZ ? [[1, 0, 0], [0, 1, 0], [0, 0, 1]] : [[0, 0, 1], [1, 0, 0], [0, 1, 0]];
    var eye0 = upZ ? [0.9, -0.9, 0.6] : [1.15, 0.6, 0.55];  // in (a, b, c)
    var centre = D.range.map(function (r) { return 0.5 * (r[0] + r[1]); });
    var cam = {};
    function resetCamera() {
      cam.az = Math.atan2(eye0[1], eye0[0]);
      cam.el = Math.atan2(eye0[2], Math.hypot(eye0[0], eye0[1]));
      cam.panX = 0; cam.panY = 0; cam.zoom = 0;  // zoom 0: fit the scene's box at the next draw
    }
    resetCamera();
    // screen right, screen up and towards the viewer, as world vectors
    function axes() {
      var ca = Math.cos(cam.az), sa = Math.sin(cam.az), ce = Math.cos(cam.el), se = Math.sin(cam.el);
      var abc = [[-sa, ca, 0], [-se * ca, -se * sa, ce], [ce * ca, ce * sa, se]];
      return abc.map(function (v) {
        return [0, 1, 2].map(function (i) { return v[0] * basis[0][i] + v[1] * basis[1][i] + v[2] * basis[2][i]; });
      });
    }
    function fitZoom(ax, w, h) {
      var lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
      for (var m = 0; m < 8; m++) {
        var p = [D.range[0][m & 1], D.range[1][(m >> 1) & 1], D.range[2][(m >> 2) & 1]];
        for (var s = 0; s < 2; s++) {
          var v = ax[s][0] * (p[0] - centre[0]) + ax[s][1] * (p[1] - centre[1]) + ax[s][2] * (p[2] - centre[2]);
          lo[s] = Math.min(lo[s], v); hi[s] = Math.max(hi[s], v);
        }
      }
      return 0.92 * Math.min(w / Math.max(hi[0] - lo[0], 1e-12), h / Math.max(hi[1] - lo[1], 1e-12));
    }
    var light = (function () { var l = [-0.35, 0.55, 1.0], s = Math.hypot(l[0], l[1], l[2]); return l.map(function (v) { return v / s; }); })();
    var LEVELS = 64, buffers = null, buffersBySamples = {};
    // a body's colour at each shading level, as the canvas's 32-bit RGBA pixel (little-endian bytes)
    bodies.forEach(function (b) {
      b.pixels = new Uint32Array(LEVELS);
      for (var l = 0; l < LEVELS; l++) {
        var f = 0.45 + 0.55 * l / (LEVELS - 1), c = b.rgb.map(function (v) { return Math.round(Math.min(255, v * f)); });
        b.pixels[l] = (255 << 24 | c[2] << 16 | c[1] << 8 | c[0]) >>> 0;
      }
    });
    // triangles rasterized with a depth buffer in the page's own script (no WebGL: a browser
    // without a GPU draws it as fast as one with), SS x SS samples per pixel for smooth edges
    // (one sample per pixel while the view moves: playing, dragging; the finer picture once it rests)
    var SS_REST = (window.devicePixelRatio || 1) >= 2 ? 1 : 2, SS = SS_REST;
    function draw(moving) {
      SS = moving ? 1 : SS_REST;
      var dpr = window.devicePixelRatio || 1;
      var w = Math.max(1, div.clientWidth), h = Math.max(1, div.clientHeight);
      var W = Math.round(w * dpr), H = Math.round(h * dpr), s = dpr * SS, WS = W * SS, HS = H * SS;
      if (canvas.width !== W || canvas.height !== H) { canvas.width = W; canvas.height = H; }
      // one set of buffers per sampling (moving, at rest), kept while the canvas keeps its size
      buffers = buffersBySamples[SS];
      if (!buffers || buffers.W !== W || buffers.H !== H) {
        var img = ctx.createImageData(W, H);
        buffers = buffersBySamples[SS] = {
          W: W, H: H, w: WS, h: HS, depth: new Float32Array(WS * HS), colour: new Uint32Array(WS * HS),
          id: new Uint16Array(WS * HS), img: img, out: new Uint32Array(img.data.buffer)};
      }
      var zbuf = buffers.depth, cbuf = buffers.colour, ibuf = buffers.id;
      zbuf.fill(-Infinity); cbuf.fill(0xffffffff); ibuf.fill(0);
      var ax = axes();
      if (!cam.zoom) { cam.zoom = fitZoom(ax, w, h); }
      var ox = s * (0.5 * w + cam.panX), oy = s * (0.5 * h + cam.panY), zm = s * cam.zoom;
      bodies.forEach(function (b, bi) {
        if (!b.shown) { return; }
        var v = vertices(b, frame), n = b.n;
        var X = new Float32Array(n), Y = new Float32Array(n), Z = new Float32Array(n);
        for (var p = 0; p < n; p++) {
          var dx = v[0][p] - centre[0], dy = v[1][p] - centre[1], dz = v[2][p] - centre[2];
          X[p] = ox + zm * (ax[0][0] * dx + ax[0][1] * dy + ax[0][2] * dz);
          Y[p] = oy - zm * (ax[1][0] * dx + ax[1][1] * dy + ax[1][2] * dz);
          Z[p] = zm * (ax[2][0] * dx + ax[2][1] * dy + ax[2][2] * dz);
        }
        var tri = b.tri, m = tri.length / 3, pixels = b.pixels;
        for (var k = 0; k < m; k++) {
          var i0 = tri[3 * k], i1 = tri[3 * k + 1], i2 = tri[3 * k + 2];
          var x0 = X[i0], y0 = Y[i0], z0 = Z[i0], x1 = X[i1], y1 = Y[i1], z1 = Z[i1], x2 = X[i2], y2 = Y[i2], z2 = Z[i2];
          var area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
          if (!(Math.abs(area) > 1e-9)) { continue; }  // seen edge-on
          // flat, two-sided shading (a surface's orientation is not assumed); screen y points down
          var ux = x1 - x0, uy = y0 - y1, uz = z1 - z0, wx = x2 - x0, wy = y0 - y2, wz = z2 - z0;
          var nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
          var lit = Math.abs(nx * light[0] + ny * light[1] + nz * light[2]) / (Math.hypot(nx, ny, nz) || 1);
          var colour = pixels[Math.round(lit * (LEVELS - 1))];
          var xa = Math.max(0, Math.floor(Math.min(x0, x1, x2))), xb = Math.min(WS - 1, Math.ceil(Math.max(x0, x1, x2)));
          var ya = Math.max(0, Math.floor(Math.min(y0, y1, y2))), yb = Math.min(HS - 1, Math.ceil(Math.max(y0, y1, y2)));
          if (xa > xb || ya > yb) { continue; }
          var inv = 1 / area;
          // barycentric weights of the sample (x + 0.5, y + 0.5) as linear functions of x and y
          var a0x = (y1 - y2) * inv, a0y = (x2 - x1) * inv, a1x = (y2 - y0) * inv, a1y = (x0 - x2) * inv;
          for (var py = ya; py <= yb; py++) {
            var cy = py + 0.5, cx = xa + 0.5;
            var l0 = ((x1 - cx) * (y2 - cy) - (x2 - cx) * (y1 - cy)) * inv;
            var l1 = ((x2 - cx) * (y0 - cy) - (x0 - cx) * (y2 - cy)) * inv;
            var row = py * WS, inside = false;
            for (var px = xa; px <= xb; px++, l0 += a0x, l1 += a1x) {
              var l2 = 1 - l0 - l1;
              if (l0 < 0 || l1 < 0 || l2 < 0) { if (inside) { break; } continue; }
              inside = true;
              var z = l0 * z0 + l1 * z1 + l2 * z2, o = row + px;
              if (z > zbuf[o]) { zbuf[o] = z; cbuf[o] = colour; ibuf[o] = bi + 1; }
            }
          }
        }
      });
      var out = buffers.out;
      if (SS === 1) { out.set(cbuf); } else {
        for (var yy = 0; yy < H; yy++) {  // the mean of the 2 x 2 samples of each pixel
          for (var xx = 0; xx < W; xx++) {
            var o0 = 2 * yy * WS + 2 * xx, c0 = cbuf[o0], c1 = cbuf[o0 + 1], c2 = cbuf[o0 + WS], c3 = cbuf[o0 + WS + 1];
            var r = ((c0 & 255) + (c1 & 255) + (c2 & 255) + (c3 & 255)) >> 2;
            var g = ((c0 >> 8 & 255) + (c1 >> 8 & 255) + (c2 >> 8 & 255) + (c3 >> 8 & 255)) >> 2;
            var bl = ((c0 >> 16 & 255) + (c1 >> 16 & 255) + (c2 >> 16 & 255) + (c3 >> 16 & 255)) >> 2;
            out[yy * W + xx] = (255 << 24 | bl << 16 | g << 8 | r) >>> 0;
          }
        }
      }
      ctx.putImageData(buffers.img, 0, 0);
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      drawTriad(ax, h);
      drawScaleBar(w, h, cam.zoom);
    }
    function drawTriad(ax, h) {
      var x0 = 42, y0 = h - 42, L = 26, names = ['x', 'y', 'z'], colours = ['#c33', '#3a3', '#33c'];
      ctx.lineWidth = 2; ctx.font = '12px sans-serif'; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
      for (var i = 0; i < 3; i++) {
        var sx = ax[0][i], sy = -ax[1][i];
        ctx.strokeStyle = ctx.fillStyle = colours[i];
        ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + L * sx, y0 + L * sy); ctx.stroke();
        ctx.fillText(names[i], x0 + (L + 9) * sx, y0 + (L + 9) * sy);
      }
    }
    function drawScaleBar(w, h, zm) {
      var target = 120 / zm, p = Math.pow(10, Math.floor(Math.log10(target))), len = p;
      [2, 5, 10].forEach(function (f) { if (f * p <= target) { len = f * p; } });
      var px = len * zm, x1 = w - 20, y = h - 20;
      ctx.strokeStyle = ctx.fillStyle = '#333'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x1 - px, y - 4); ctx.lineTo(x1 - px, y); ctx.lineTo(x1, y); ctx.lineTo(x1, y - 4); ctx.stroke();
      ctx.font = '12px sans-serif'; ctx.textAlign = 'center'; ctx.textBaseline = 'bottom';
      ctx.fillText(+len.toPrecision(3) + ' m', x1 - 0.5 * px, y - 5);
    }
    // the body drawn at a point of the canvas [CSS px]
    function pick(px, py) {
      if (!buffers) { return null; }
      var s = (window.devicePixelRatio || 1) * SS, x = Math.floor(px * s), y = Math.floor(py * s);
      if (x < 0 || y < 0 || x >= buffers.w || y >= buffers.h) { return null; }
      var id = buffers.id[y * buffers.w + x];
      return id ? bodies[id - 1] : null;
    }
    var pendingDraw = false, moving = false, restTimer = null;
    function requestDraw(move) {
      if (move) {
        moving = true;
        clearTimeout(restTimer);
        restTimer = setTimeout(function () { moving = false; requestDraw(); }, 250);
      }
      if (pendingDraw) { return; }
      pendingDraw = true;
      window.requestAnimationFrame(function () { pendingDraw = false; draw(moving); });
    }

    var drag = null;
    canvas.addEventListener('contextmenu', function (ev) { ev.preventDefault(); });
    canvas.addEventListener('pointerdown', function (ev) {
      drag = {x: ev.clientX, y: ev.clientY, pan: ev.shiftKey || ev.button !== 0};
      canvas.setPointerCapture(ev.pointerId);
      canvas.style.cursor = 'grabbing';
      tip.style.display = 'none';
    });
    canvas.addEventListener('pointermove', function (ev) {
      if (drag) {
        var dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
        drag.x = ev.clientX; drag.y = ev.clientY;
        if (drag.pan) { cam.panX += dx; cam.panY += dy; } else {
          cam.az -= 0.008 * dx;
          cam.el = Math.max(-1.55, Math.min(1.55, cam.el + 0.008 * dy));
        }
        requestDraw(true);
        return;
      }
      var box = canvas.getBoundingClientRect(), b = pick(ev.clientX - box.left, ev.clientY - box.top);
      if (b) {
        tip.textContent = b.name + (b.nq ? ' (' + b.source + ')' : '');
        tip.style.left = (ev.clientX - box.left + 12) + 'px'; tip.style.top = (ev.clientY - box.top + 12) + 'px';
        tip.style.display = 'block';
      } else { tip.style.display = 'none'; }
    });
    function release() { drag = null; canvas.style.cursor = 'grab'; }
    canvas.addEventListener('pointerup', release);
    canvas.addEventListener('pointercancel', release);
    canvas.addEventListener('pointerleave', function () { tip.style.display = 'none'; });
    canvas.addEventListener('wheel', function (ev) {
      ev.preventDefault();
      var box = canvas.getBoundingClientRect(), f = Math.exp(-0.0015 * ev.deltaY);
      // zoom about the pointer: the point under it stays put
      var mx = ev.clientX - box.left - 0.5 * box.width, my = ev.clientY - box.top - 0.5 * box.height;
      cam.panX = mx - f * (mx - cam.panX); cam.panY = my - f * (my - cam.panY);
      cam.zoom *= f;
      requestDraw(true);
    }, {passive: false});
    canvas.addEventListener('dblclick', function () { resetCamera(); requestDraw(); });
    if (window.ResizeObserver) { new ResizeObserver(function () { requestDraw(); }).observe(div); }

    var slider = document.getElementById('flexsim-time'), label = document.getElementById('flexsim-time-label');
    var scaleBox = document.getElementById('flexsim-scale'), play = document.getElementById('flexsim-play');
    var stepBox = document.getElementById('flexsim-step');
    var step = Math.max(1, Math.round(nf / 1200));  // a whole run plays in about 20 s at 60 frames/s
    stepBox.value = String(step);
    stepBox.addEventListener('change', function () {
      var s = parseInt(stepBox.value, 10);
      if (isFinite(s) && s >= 1) { step = s; } else { stepBox.value = String(step); }
    });
    slider.max = String(nf - 1);
    scaleBox.value = String(K);
    var playing = false, pending = 0;
    function show(f, move) {
      frame = Math.max(0, Math.min(nf - 1, f | 0));
      slider.value = String(frame);
      label.textContent = 't = ' + time[frame].toFixed(4) + ' s  (frame ' + (frame + 1) + ' / ' + nf + ')';
      requestDraw(move);
      return Promise.resolve();
    }
    function tick() {
      pending = 0;
      if (!playing) { return; }
      show(frame + step < nf ? frame + step : 0, true);
      pending = window.requestAnimationFrame(tick);
    }
    play.addEventListener('click', function () {
      playing = !playing;
      play.textContent = playing ? 'Pause' : 'Play';
      if (pending) { window.cancelAnimationFrame(pending); pending = 0; }  // one playback loop at most
      if (playing) { pending = window.requestAnimationFrame(tick); }
    });
    slider.addEventListener('input', function () { show(parseInt(slider.value, 10), true); });
    scaleBox.addEventListener('change', function () {
      var k = parseFloat(scaleBox.value);
      if (isFinite(k) && k >= 0) { K = k; show(frame); } else { scaleBox.value = String(K); }
    });
    label.textContent = 't = ' + time[0].toFixed(4) + ' s  (frame 1 / ' + nf + ')';
    window.flexsimProbe.mark('3D arrays decoded');
    draw(false);
    window.flexsimProbe.mark('3D view drawn');
    var box = div.getBoundingClientRect();
    // the middle vertex of each body at the last frame and the initial scale, for the tests
    window.flexsimProbe.extra.lastVertices = bodies.map(function (b) {
      var v = vertices(b, nf - 1), p = Math.floor(b.n / 2);
      return [v[0][p], v[1][p], v[2][p]].join(',');
    }).join(';');
    window.flexsimProbe.extra.frames = nf;
    window.flexsimProbe.extra.sceneRect = [box.left + window.scrollX, box.top + window.scrollY, box.width,
                                           box.height].map(Math.round).join(',');
    div.dataset.frames = String(nf);
    window.flexsimScene = {
      frames: nf, setFrame: show, setScale: function (k) { K = k; scaleBox.value = String(k); return show(frame); },
      // draw frame f now, as while playing (moving) or at rest; the milliseconds it took
      setView: function (azimuth, elevation) {
        cam.az = azimuth; cam.el = Math.max(-1.55, Math.min(1.55, elevation)); cam.panX = 0; cam.panY = 0; cam.zoom = 0;
        draw(false);
      },
      project: function (x, y, z) {
        var ax = axes(), d = [x - centre[0], y - centre[1], z - centre[2]], w = div.clientWidth, h = div.clientHeight;
        return [0.5 * w + cam.panX + cam.zoom * (ax[0][0] * d[0] + ax[0][1] * d[1] + ax[0][2] * d[2]),
                0.5 * h + cam.panY - cam.zoom * (ax[1][0] * d[0] + ax[1][1] * d[1] + ax[1][2] * d[2])];
      },
      bodyAt: function (px, py) { var b = pick(px, py); return b ? b.name : null; },
      drawFrame: function (f, moving) {
        frame = Math.max(0, Math.min(nf - 1, f | 0));
        var t0 = performance.now();
        draw(Boolean(moving));
        return performance.now() - t0;
      }
    };
    return Promise.resolve();
  }
})();
"""
