"""The page's 3D viewer: a small script over plotly.js's WebGL ``mesh3d`` traces.

After the page's first screen is painted (it registers its set-up in the probe's ``after``
list, :mod:`flexsim.report.page`) it reads the JSON of ``#flexsim-scene-data`` (:func:`flexsim.report.scene3d.scene_payload`),
draws one ``mesh3d`` trace per body in ``#flexsim-scene`` and, on every frame change,
evaluates ``x_i = r + R (c_i + K sum_k modes[k, i] q_k)`` (the kinematics of
:mod:`flexsim.animation.scene`) and restyles the traces. Controls: play/pause, a time slider,
the deformation scale K (number field; 0 shows the rigid motion alone) and the frames
advanced per step of the playback. When drawn it
reports the number of frames to the page's probe (``<body data-frames>``), the world position
of each body's middle vertex at the last frame (``data-last-vertices``: the check of this
script's kinematics in ``tests/flexsim/report/test_report_browser.py``) and exposes
``window.flexsimScene = {frames, setFrame(i), setScale(K)}``.
"""

VIEWER_JS = r"""
(function () {
  var holder = document.getElementById('flexsim-scene-data');
  var div = document.getElementById('flexsim-scene');
  if (!holder || !div) { return; }
  // set up after the first screen is painted (the page's finishing script calls it): WebGL's
  // start in the browser costs seconds on a software renderer and must not hold the page back
  window.flexsimProbe.after.push(setUp);
  function setUp() {
    window.flexsimProbe.mark('3D set-up start');
    div.textContent = '';
    var D = JSON.parse(holder.textContent);
    function bytes(s) {
      var b = atob(s), u = new Uint8Array(b.length);
      for (var i = 0; i < b.length; i++) { u[i] = b.charCodeAt(i); }
      return u.buffer;
    }
    function f32(s) { return new Float32Array(bytes(s)); }
    function u32(s) { return new Uint32Array(bytes(s)); }
    var time = f32(D.time), nf = time.length, K = D.scale, frame = 0;
    var bodies = D.bodies.map(function (b) {
      var tri = u32(b.triangles), m = tri.length / 3;
      var I = new Uint32Array(m), J = new Uint32Array(m), L = new Uint32Array(m);
      for (var t = 0; t < m; t++) { I[t] = tri[3 * t]; J[t] = tri[3 * t + 1]; L[t] = tri[3 * t + 2]; }
      return {name: b.name, source: b.source, color: b.color, n: b.n, nq: b.nq, c: f32(b.points),
              modes: f32(b.modes), r: f32(b.position), R: f32(b.rotation), q: f32(b.q), i: I, j: J, k: L};
    });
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
    var traces = bodies.map(function (b) {
      var v = vertices(b, 0);
      return {type: 'mesh3d', name: b.name + (b.nq ? ' (' + b.source + ')' : ''), x: v[0], y: v[1], z: v[2],
              i: b.i, j: b.j, k: b.k, color: b.color, flatshading: true, showlegend: true,
              lighting: {ambient: 0.65, diffuse: 0.6, specular: 0.1, roughness: 0.8}, hoverinfo: 'name'};
    });
    var span = D.range.map(function (r) { return r[1] - r[0]; });
    var big = Math.max(span[0], span[1], span[2]);
    var up = D.up === 'z' ? {x: 0, y: 0, z: 1} : {x: 0, y: 1, z: 0};
    var eye = D.up === 'z' ? {x: 0.9, y: -0.9, z: 0.6} : {x: 0.6, y: 0.55, z: 1.15};
    var layout = {
      margin: {l: 0, r: 0, t: 0, b: 0}, uirevision: 'keep', showlegend: true,
      legend: {x: 0, y: 1},
      scene: {aspectmode: 'manual', camera: {up: up, eye: eye},
              aspectratio: {x: span[0] / big, y: span[1] / big, z: span[2] / big},
              xaxis: {range: D.range[0], title: {text: 'x [m]'}},
              yaxis: {range: D.range[1], title: {text: 'y [m]'}},
              zaxis: {range: D.range[2], title: {text: 'z [m]'}}}
    };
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
    var busy = false, wanted = null, playing = false;
    function show(f) {
      frame = Math.max(0, Math.min(nf - 1, f | 0));
      slider.value = String(frame);
      label.textContent = 't = ' + time[frame].toFixed(4) + ' s  (frame ' + (frame + 1) + ' / ' + nf + ')';
      if (busy) { wanted = frame; return Promise.resolve(); }
      busy = true;
      var xs = [], ys = [], zs = [], idx = [];
      bodies.forEach(function (b, t) { var v = vertices(b, frame); xs.push(v[0]); ys.push(v[1]); zs.push(v[2]); idx.push(t); });
      return Plotly.restyle(div, {x: xs, y: ys, z: zs}, idx).then(function () {
        busy = false;
        if (wanted !== null) { var w = wanted; wanted = null; return show(w); }
      });
    }
    function tick() {
      if (!playing) { return; }
      show(frame + step < nf ? frame + step : 0).then(function () { window.requestAnimationFrame(tick); });
    }
    play.addEventListener('click', function () {
      playing = !playing;
      play.textContent = playing ? 'Pause' : 'Play';
      if (playing) { window.requestAnimationFrame(tick); }
    });
    slider.addEventListener('input', function () { show(parseInt(slider.value, 10)); });
    scaleBox.addEventListener('change', function () {
      var k = parseFloat(scaleBox.value);
      if (isFinite(k) && k >= 0) { K = k; show(frame); } else { scaleBox.value = String(K); }
    });
    label.textContent = 't = ' + time[0].toFixed(4) + ' s  (frame 1 / ' + nf + ')';
    window.flexsimProbe.mark('3D arrays decoded');
    var drawn = Plotly.newPlot(div, traces, layout, {responsive: true, displaylogo: false}).then(function () {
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
    });
    window.flexsimScene = {frames: nf, setFrame: show, setScale: function (k) { K = k; scaleBox.value = String(k); return show(frame); }};
    return drawn;
  }
})();
"""
