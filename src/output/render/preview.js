// wireplan preview: a 2D-canvas orthographic renderer of the embedded schedule.
// Drag to orbit, wheel to zoom, slider / play / arrow keys to step through the print order;
// with the schedule's stiffness figures, a checkbox colours the touched nodes by compliance.
(function () {
  'use strict';
  var data = JSON.parse(document.getElementById('schedule').textContent);
  var V = data.vertices, E = data.edges, S = data.steps;
  var canvas = document.getElementById('view');
  var ctx = canvas.getContext('2d');
  var slider = document.getElementById('step');
  var playButton = document.getElementById('play');
  var label = document.getElementById('label');
  var stateEl = document.getElementById('state');
  var movesBefore = JSON.parse(document.getElementById('moves').textContent);
  var nozzle = (data.printer && data.printer.nozzle) || { cone_half_angle_deg: 30, cone_length_mm: 15 };
  // The compliance ramp and scale (from the page's Rust side), and the figures per step.
  var rampEl = document.getElementById('compliance-data');
  var ramp = rampEl ? JSON.parse(rampEl.textContent) : null;
  var perStep = ramp && data.stiffness ? data.stiffness.per_step : null;
  var toggle = document.getElementById('compliance');

  var stepOf = new Array(E.length).fill(-1);
  S.forEach(function (s, i) { if (stepOf[s.edge] < 0) stepOf[s.edge] = i; });

  // Centre and size of the model.
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  V.forEach(function (v) { for (var c = 0; c < 3; c++) { lo[c] = Math.min(lo[c], v[c]); hi[c] = Math.max(hi[c], v[c]); } });
  if (!V.length) { lo = [0, 0, 0]; hi = [1, 1, 1]; }
  var centre = [0, 1, 2].map(function (c) { return (lo[c] + hi[c]) / 2; });
  var radius = Math.max(1e-6, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);

  function number(text, fallback) { var x = parseFloat(text); return isFinite(x) ? x : fallback; }
  var params = new URLSearchParams(window.location.search);
  var azimuth = number(params.get('azimuth'), 30);
  var elevation = Math.max(-89, Math.min(89, number(params.get('elevation'), 20)));
  var zoom = 1;
  var step = 0;
  var timer = null;
  var byCompliance = false;

  // The colour of c mm/N, with the arithmetic of the pictures' ramp (compliance.rs).
  function complianceColour(c) {
    var t = ramp.clamp_mm_per_n > 0 ? Math.min(c / ramp.clamp_mm_per_n, 1) : 0;
    var stops = ramp.ramp, n = stops.length - 1;
    var x = Math.max(0, Math.min(1, t)) * n;
    var i = Math.min(Math.floor(x), n - 1), f = x - i;
    var hex = '#';
    for (var k = 0; k < 3; k++) {
      var v = Math.round(stops[i][k] + (stops[i + 1][k] - stops[i][k]) * f);
      hex += (v < 16 ? '0' : '') + v.toString(16);
    }
    return hex;
  }

  // Per vertex: the largest start/end compliance of the printed steps touching it, or null.
  function nodeValues() {
    var val = new Array(V.length).fill(null);
    for (var k = 0; k < step; k++) {
      var s = S[k], p = perStep[k];
      [[s.from, p.start_compliance_mm_per_n], [s.to, p.end_compliance_mm_per_n]].forEach(function (vc) {
        if (vc[1] === null || vc[1] === undefined) return;
        val[vc[0]] = val[vc[0]] === null ? vc[1] : Math.max(val[vc[0]], vc[1]);
      });
    }
    return val;
  }

  function dots() {
    var out = [];
    if (!byCompliance) return out;
    nodeValues().forEach(function (c, v) { if (c !== null) out.push([v, complianceColour(c)]); });
    return out;
  }

  function mmPerN(c) { return c === null || c === undefined ? '\u2013' : c.toPrecision(3) + ' mm/N'; }

  function printedCount() { return step; }

  function writeState() {
    var cur = step > 0 ? S[step - 1] : null;
    var fig = cur && perStep ? perStep[step - 1] : null;
    stateEl.textContent = JSON.stringify({
      step: step,
      printed: printedCount(),
      total: S.length,
      edges: E.length,
      unprinted: (data.unprinted || []).length,
      status: data.status,
      playing: timer !== null,
      azimuth: azimuth,
      elevation: elevation,
      zoom: zoom,
      motion: movesBefore !== null,
      stiffness: perStep !== null,
      colourBy: byCompliance ? 'compliance' : 'order',
      dots: dots(),
      current: cur ? {
        index: step - 1, edge: cur.edge, from: cur.from, to: cur.to, strip: cur.strip, orientation: cur.orientation,
        moves: movesBefore ? movesBefore[step - 1].length : null,
        start_compliance_mm_per_n: fig ? fig.start_compliance_mm_per_n : null,
        end_compliance_mm_per_n: fig ? fig.end_compliance_mm_per_n : null
      } : null
    });
    label.textContent = cur
      ? 'step ' + step + ' / ' + S.length + ': edge ' + cur.edge + ' (' + cur.from + ' \u2192 ' + cur.to + '), strip ' + cur.strip
        + (fig ? '; touch: start ' + mmPerN(fig.start_compliance_mm_per_n) + ', end ' + mmPerN(fig.end_compliance_mm_per_n) : '')
      : 'step 0 / ' + S.length + ' (' + data.status + ')';
  }

  function basis() {
    var a = azimuth * Math.PI / 180, e = elevation * Math.PI / 180;
    var d = [Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e)];
    var r = [-Math.sin(a), Math.cos(a), 0];
    var u = [d[1] * r[2] - d[2] * r[1], d[2] * r[0] - d[0] * r[2], d[0] * r[1] - d[1] * r[0]];
    return { d: d, r: r, u: u };
  }

  function draw() {
    var dpr = window.devicePixelRatio || 1;
    var w = canvas.clientWidth || window.innerWidth || 800;
    var h = canvas.clientHeight || (window.innerHeight - 44) || 556;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, w, h);
    var b = basis();
    var scale = zoom * 0.45 * Math.min(w, h) / radius;
    function project(p) {
      var q = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
      return [
        w / 2 + scale * (q[0] * b.r[0] + q[1] * b.r[1] + q[2] * b.r[2]),
        h / 2 - scale * (q[0] * b.u[0] + q[1] * b.u[1] + q[2] * b.u[2]),
        q[0] * b.d[0] + q[1] * b.d[1] + q[2] * b.d[2]
      ];
    }
    var P = V.map(project);

    // The platform: a ring around the model's base, for orientation.
    ctx.strokeStyle = '#c8d8e8';
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (var i = 0; i <= 64; i++) {
      var t = i / 64 * 2 * Math.PI;
      var p = project([centre[0] + radius * Math.cos(t), centre[1] + radius * Math.sin(t), 0]);
      if (i === 0) ctx.moveTo(p[0], p[1]); else ctx.lineTo(p[0], p[1]);
    }
    ctx.stroke();

    var order = E.map(function (e, k) { return k; });
    order.sort(function (x, y) {
      var dx = P[E[x][0]][2] + P[E[x][1]][2], dy = P[E[y][0]][2] + P[E[y][1]][2];
      return dx - dy || x - y;
    });
    ctx.lineCap = 'round';
    order.forEach(function (k) {
      var s = stepOf[k];
      var a = P[E[k][0]], c = P[E[k][1]];
      ctx.setLineDash([]);
      if (s < 0) { ctx.strokeStyle = '#d62728'; ctx.lineWidth = 2; ctx.setLineDash([5, 4]); }
      else if (s === step - 1) { ctx.strokeStyle = '#ff7f0e'; ctx.lineWidth = 4; }
      else if (s < step) { ctx.strokeStyle = '#333333'; ctx.lineWidth = 1.5; }
      else { ctx.strokeStyle = '#d9d9d9'; ctx.lineWidth = 1; }
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(c[0], c[1]);
      ctx.stroke();
    });
    ctx.setLineDash([]);
    if (byCompliance) drawDots(P, w, h);

    if (step > 0 && movesBefore) drawMoves(movesBefore[step - 1], project);
    if (step > 0) drawNozzle(S[step - 1], project);

    ctx.fillStyle = '#555';
    ctx.font = '12px system-ui, sans-serif';
    ctx.fillText((data.source || 'schedule') + ' \u2014 ' + data.status + ', ' + S.length + ' of ' + E.length + ' edges', 10, 18);
  }

  // The touched nodes far to near (ties by vertex), each in its compliance's colour, and
  // the ramp's legend at the bottom left.
  function drawDots(P, w, h) {
    var list = dots();
    list.sort(function (x, y) { return P[x[0]][2] - P[y[0]][2] || x[0] - y[0]; });
    ctx.lineWidth = 0.75;
    ctx.strokeStyle = '#333333';
    list.forEach(function (d) {
      ctx.fillStyle = d[1];
      ctx.beginPath();
      ctx.arc(P[d[0]][0], P[d[0]][1], 4, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    });
    var x0 = 12, y0 = h - 30, len = Math.min(200, w / 3);
    for (var j = 0; j < 24; j++) {
      ctx.fillStyle = complianceColour(j / 23 * ramp.clamp_mm_per_n);
      ctx.fillRect(x0 + len * j / 24, y0, len / 24 + 0.5, 8);
    }
    ctx.fillStyle = '#333333';
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'left';
    ctx.fillText('0 mm/N', x0, y0 - 4);
    ctx.textAlign = 'right';
    ctx.fillText(ramp.top_label.replace('>=', '\u2265'), x0 + len, y0 - 4);
    ctx.textAlign = 'left';
    ctx.fillText('node touch compliance: blue stiff, red floppy (linear)', x0 + len + 10, y0 + 8);
  }

  // The moves that led to the current strand (lift, turn, travel, approach), dashed.
  function drawMoves(path, project) {
    if (!path.length) return;
    ctx.save();
    ctx.strokeStyle = '#2ca02c';
    ctx.lineWidth = 1.5;
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    path.forEach(function (p, k) { var q = project(p); if (k === 0) ctx.moveTo(q[0], q[1]); else ctx.lineTo(q[0], q[1]); });
    ctx.stroke();
    ctx.restore();
  }

  // The nozzle cone from the tip (the current step's end vertex) up along its orientation.
  function drawNozzle(s, project) {
    var tip = V[s.to], w = s.orientation;
    var n = Math.hypot(w[0], w[1], w[2]) || 1;
    w = [w[0] / n, w[1] / n, w[2] / n];
    var len = nozzle.cone_length_mm, rad = len * Math.tan(nozzle.cone_half_angle_deg * Math.PI / 180);
    var helper = Math.abs(w[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0];
    var e1 = [w[1] * helper[2] - w[2] * helper[1], w[2] * helper[0] - w[0] * helper[2], w[0] * helper[1] - w[1] * helper[0]];
    var m = Math.hypot(e1[0], e1[1], e1[2]);
    e1 = [e1[0] / m, e1[1] / m, e1[2] / m];
    var e2 = [w[1] * e1[2] - w[2] * e1[1], w[2] * e1[0] - w[0] * e1[2], w[0] * e1[1] - w[1] * e1[0]];
    var base = [tip[0] + w[0] * len, tip[1] + w[1] * len, tip[2] + w[2] * len];
    var T = project(tip);
    var ring = [];
    for (var i = 0; i <= 24; i++) {
      var t = i / 24 * 2 * Math.PI, c = Math.cos(t) * rad, d = Math.sin(t) * rad;
      ring.push(project([base[0] + e1[0] * c + e2[0] * d, base[1] + e1[1] * c + e2[1] * d, base[2] + e1[2] * c + e2[2] * d]));
    }
    ctx.fillStyle = 'rgba(31, 119, 180, 0.18)';
    ctx.strokeStyle = 'rgba(31, 119, 180, 0.9)';
    ctx.lineWidth = 1.5;
    for (var j = 0; j < 24; j++) {
      ctx.beginPath();
      ctx.moveTo(T[0], T[1]);
      ctx.lineTo(ring[j][0], ring[j][1]);
      ctx.lineTo(ring[j + 1][0], ring[j + 1][1]);
      ctx.closePath();
      ctx.fill();
    }
    ctx.beginPath();
    ring.forEach(function (p, k) { if (k === 0) ctx.moveTo(p[0], p[1]); else ctx.lineTo(p[0], p[1]); });
    for (var g = 0; g < 24; g += 6) { ctx.moveTo(T[0], T[1]); ctx.lineTo(ring[g][0], ring[g][1]); }
    ctx.stroke();
    var top = project([tip[0] + w[0] * len * 2.5, tip[1] + w[1] * len * 2.5, tip[2] + w[2] * len * 2.5]);
    ctx.strokeStyle = '#1f77b4';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(T[0], T[1]);
    ctx.lineTo(top[0], top[1]);
    ctx.stroke();
  }

  function setStep(n) {
    var k = Math.round(Number(n));
    if (!isFinite(k)) k = 0;
    step = Math.max(0, Math.min(S.length, k));
    slider.value = String(step);
    writeState();
    draw();
    return step;
  }

  function stop() {
    if (timer !== null) { clearInterval(timer); timer = null; }
    playButton.textContent = 'Play';
    writeState();
  }

  function play() {
    if (timer !== null) { stop(); return; }
    if (step >= S.length) setStep(0);
    playButton.textContent = 'Pause';
    var every = Math.max(10, Math.min(120, 20000 / Math.max(1, S.length)));
    timer = setInterval(function () {
      if (step >= S.length) { stop(); return; }
      setStep(step + 1);
    }, every);
    writeState();
  }

  function setCompliance(on) {
    byCompliance = perStep !== null && !!on;
    if (toggle) toggle.checked = byCompliance;
    writeState();
    draw();
    return byCompliance;
  }

  slider.max = String(S.length);
  if (toggle) {
    toggle.checked = false;
    toggle.addEventListener('change', function () { setCompliance(toggle.checked); });
  }
  slider.addEventListener('input', function () { stop(); setStep(slider.value); });
  playButton.addEventListener('click', play);
  window.addEventListener('keydown', function (ev) {
    if (ev.key === 'ArrowRight') { stop(); setStep(step + 1); }
    else if (ev.key === 'ArrowLeft') { stop(); setStep(step - 1); }
    else if (ev.key === ' ') { ev.preventDefault(); play(); }
  });

  var drag = null;
  canvas.addEventListener('pointerdown', function (ev) {
    drag = { x: ev.clientX, y: ev.clientY };
    canvas.setPointerCapture(ev.pointerId);
    canvas.style.cursor = 'grabbing';
  });
  canvas.addEventListener('pointermove', function (ev) {
    if (!drag) return;
    azimuth -= (ev.clientX - drag.x) * 0.5;
    elevation = Math.max(-89, Math.min(89, elevation + (ev.clientY - drag.y) * 0.5));
    drag = { x: ev.clientX, y: ev.clientY };
    writeState();
    draw();
  });
  function endDrag() { drag = null; canvas.style.cursor = 'grab'; }
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  canvas.addEventListener('wheel', function (ev) {
    ev.preventDefault();
    zoom = Math.max(0.1, Math.min(40, zoom * Math.exp(-ev.deltaY * 0.0015)));
    writeState();
    draw();
  }, { passive: false });
  window.addEventListener('resize', draw);

  window.wireplan = {
    get step() { return step; },
    setStep: setStep,
    printedCount: printedCount,
    setCompliance: setCompliance,
    play: play,
    stop: stop,
    data: data
  };

  var initial = parseInt(params.get('step'), 10);
  setStep(isFinite(initial) ? initial : S.length);
  // `?compliance` clicks the checkbox, as a user would.
  if (params.has('compliance') && toggle) toggle.click();
  if (params.has('play')) play();
})();
