// pbvr's browser viewer (docs/service.md): orbit / pan / zoom, an opacity editor over the field's
// histogram, colour presets, passes and seed; each change streams a progressive frame from
// POST /stream (server-sent events), cancelling the one before it. No libraries, no network
// beyond this server. window.pbvr exposes the state for tests.
'use strict';
(() => {
  const $ = (id) => document.getElementById(id);
  const token = new URLSearchParams(location.hash.slice(1)).get('token');
  const headers = (extra) => Object.assign(token ? { Authorization: 'Bearer ' + token } : {}, extra || {});
  const client = 'viewer-' + Math.random().toString(36).slice(2);
  const state = window.pbvr = {
    info: null, histogram: null, camera: null, tf: null, passes: 100, seed: 1, moved: false,
    requests: 0, lastRequest: null, final: null, converged: false, frames: 0, error: null,
  };
  let scenePoints = null, controller = null;

  // Colour presets: x in [0, 1] over the opacity points' span; "scene" is the scene file's own.
  const presets = {
    'Cool to Warm': [0, 0.23, 0.299, 0.754, 0.5, 0.865, 0.865, 0.865, 1, 0.706, 0.016, 0.150],
    'Grayscale': [0, 0, 0, 0, 1, 1, 1, 1],
    'Black-Body': [0, 0, 0, 0, 0.39, 0.9, 0.2, 0.15, 0.58, 0.9, 0.6, 0.2, 0.84, 0.9, 0.9, 0.2, 1, 1, 1, 1],
    'Blue to Yellow': [0, 0.02, 0.1, 0.45, 0.5, 0.2, 0.7, 0.6, 1, 1, 0.95, 0.2],
  };

  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const add = (a, b) => a.map((v, i) => v + b[i]);
  const mul = (a, s) => a.map((v) => v * s);
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => mul(a, 1 / Math.hypot(a[0], a[1], a[2]));
  // Rodrigues: v rotated by `angle` about unit axis k.
  const rotate = (v, k, angle) => {
    const c = Math.cos(angle), s = Math.sin(angle);
    return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
  };

  function fittedCamera(b) {
    const c = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2];
    const r = Math.hypot(b[1] - b[0], b[3] - b[2], b[5] - b[4]) / 2;
    return { position: add(c, [0, 0, r / Math.sin(Math.PI / 12)]), focal_point: c, view_up: [0, 1, 0], view_angle: 30 };
  }

  function orbit(dx, dy) {
    const cam = state.camera, f = cam.focal_point;
    let d = sub(cam.position, f), up = norm(cam.view_up);
    const right = norm(cross(up, d));
    d = rotate(d, up, -dx * 0.01);
    const r2 = rotate(right, up, -dx * 0.01);
    d = rotate(d, r2, dy * 0.01);
    up = norm(rotate(up, r2, dy * 0.01));
    cam.position = add(f, d);
    cam.view_up = up;
  }

  function pan(dx, dy) {
    const cam = state.camera, img = $('image');
    const d = sub(cam.position, cam.focal_point), dist = Math.hypot(d[0], d[1], d[2]);
    const scale = 2 * dist * Math.tan(((cam.view_angle || 30) * Math.PI) / 360) / (img.naturalHeight || 512);
    const up = norm(cam.view_up), right = norm(cross(d, up));
    const move = add(mul(right, dx * scale), mul(up, dy * scale));
    cam.position = add(cam.position, move);
    cam.focal_point = add(cam.focal_point, move);
  }

  function zoom(steps) {
    const cam = state.camera;
    cam.position = add(cam.focal_point, mul(sub(cam.position, cam.focal_point), Math.pow(1.1, steps)));
  }

  // The transfer-function editor: opacity points (x, alpha) over the histogram.
  const tfCanvas = $('tf'), pad = 6;
  function span() {
    const p = state.tf.Points, xs = p.filter((_, i) => i % 4 === 0);
    const lo = Math.min(...xs), hi = Math.max(...xs);
    return [lo, hi > lo ? hi : lo + 1];
  }
  const toCanvas = (x, a) => {
    const [lo, hi] = span(), w = tfCanvas.width - 2 * pad, h = tfCanvas.height - 2 * pad;
    return [pad + ((x - lo) / (hi - lo)) * w, pad + (1 - a) * h];
  };
  const fromCanvas = (cx, cy) => {
    const [lo, hi] = span(), w = tfCanvas.width - 2 * pad, h = tfCanvas.height - 2 * pad;
    const clamp = (v, a, b) => Math.min(b, Math.max(a, v));
    return [lo + clamp((cx - pad) / w, 0, 1) * (hi - lo), clamp(1 - (cy - pad) / h, 0, 1)];
  };
  state.pointOnScreen = (i) => {  // page coordinates of opacity point i (tests drag it)
    const [cx, cy] = toCanvas(state.tf.Points[4 * i], state.tf.Points[4 * i + 1]);
    const r = tfCanvas.getBoundingClientRect();
    return [r.left + cx, r.top + cy];
  };

  function drawTf() {
    const g = tfCanvas.getContext('2d'), W = tfCanvas.width, H = tfCanvas.height;
    g.clearRect(0, 0, W, H);
    const hist = state.histogram;
    if (hist && hist.counts.length) {
      // Field values v map to the points' x as the scene's `range` says (x itself without one).
      const [lo, hi] = span(), range = state.tf.range || [lo, hi];
      const max = Math.log1p(Math.max(...hist.counts)), n = hist.counts.length;
      g.fillStyle = '#3a4a5a';
      hist.counts.forEach((c, i) => {
        const v0 = hist.range[0] + ((hist.range[1] - hist.range[0]) * i) / n;
        const v1 = hist.range[0] + ((hist.range[1] - hist.range[0]) * (i + 1)) / n;
        const x0 = lo + ((v0 - range[0]) / (range[1] - range[0])) * (hi - lo);
        const x1 = lo + ((v1 - range[0]) / (range[1] - range[0])) * (hi - lo);
        const [a] = toCanvas(x0, 0), [b] = toCanvas(x1, 0), top = (Math.log1p(c) / max) * (H - 2 * pad);
        g.fillRect(a, H - pad - top, Math.max(1, b - a), top);
      });
    }
    const p = state.tf.Points;
    g.strokeStyle = '#eee';
    g.beginPath();
    for (let i = 0; i < p.length; i += 4) {
      const [cx, cy] = toCanvas(p[i], p[i + 1]);
      i === 0 ? g.moveTo(cx, cy) : g.lineTo(cx, cy);
    }
    g.stroke();
    g.fillStyle = '#fc0';
    for (let i = 0; i < p.length; i += 4) {
      const [cx, cy] = toCanvas(p[i], p[i + 1]);
      g.beginPath();
      g.arc(cx, cy, 4, 0, 2 * Math.PI);
      g.fill();
    }
  }

  function nearestPoint(cx, cy) {
    const p = state.tf.Points;
    let best = -1, bestD = 8;
    for (let i = 0; i < p.length / 4; ++i) {
      const [x, y] = toCanvas(p[4 * i], p[4 * i + 1]), d = Math.hypot(x - cx, y - cy);
      if (d < bestD) { best = i; bestD = d; }
    }
    return best;
  }

  function setupTfEditor() {
    let dragging = -1;
    const local = (e) => { const r = tfCanvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
    tfCanvas.addEventListener('mousedown', (e) => {
      const [cx, cy] = local(e);
      dragging = nearestPoint(cx, cy);
      if (dragging < 0) {  // a new point, kept in x order
        const [x, a] = fromCanvas(cx, cy), p = state.tf.Points;
        let at = 0;
        while (at < p.length / 4 && p[4 * at] <= x) ++at;
        p.splice(4 * at, 0, x, a, 0.5, 0);
        dragging = at;
        drawTf();
        requestFrame();
      }
    });
    window.addEventListener('mousemove', (e) => {
      if (dragging < 0) return;
      const [cx, cy] = local(e), p = state.tf.Points, n = p.length / 4;
      let [x, a] = fromCanvas(cx, cy);
      const first = dragging === 0, last = dragging === n - 1;
      if (first || last) x = p[4 * dragging];  // the ends keep their x: the span stays
      else x = Math.min(p[4 * (dragging + 1)], Math.max(p[4 * (dragging - 1)], x));
      p[4 * dragging] = x;
      p[4 * dragging + 1] = a;
      drawTf();
    });
    window.addEventListener('mouseup', () => {
      if (dragging >= 0) { dragging = -1; requestFrame(); }
    });
    tfCanvas.addEventListener('dblclick', (e) => {
      const [cx, cy] = local(e), i = nearestPoint(cx, cy), p = state.tf.Points;
      if (i > 0 && i < p.length / 4 - 1) { p.splice(4 * i, 4); drawTf(); requestFrame(); }
    });
  }

  function setupPresets() {
    const sel = $('preset');
    const names = ['Scene'].concat(Object.keys(presets));
    for (const n of names) { const o = document.createElement('option'); o.textContent = n; sel.appendChild(o); }
    sel.addEventListener('change', () => {
      if (sel.value === 'Scene') state.tf.RGBPoints = state.info.scene.transfer_function.RGBPoints.slice();
      else {
        const [lo, hi] = span(), p = presets[sel.value], rgb = [];
        for (let i = 0; i < p.length; i += 4) rgb.push(lo + p[i] * (hi - lo), p[i + 1], p[i + 2], p[i + 3]);
        state.tf.RGBPoints = rgb;
      }
      requestFrame();
    });
  }

  function setupCamera() {
    const img = $('image');
    let last = null, mode = null;
    img.addEventListener('contextmenu', (e) => e.preventDefault());
    img.addEventListener('mousedown', (e) => {
      last = [e.clientX, e.clientY];
      mode = e.button === 2 || e.shiftKey ? 'pan' : 'orbit';
      e.preventDefault();
    });
    window.addEventListener('mousemove', (e) => {
      if (!last) return;
      const dx = e.clientX - last[0], dy = e.clientY - last[1];
      last = [e.clientX, e.clientY];
      if (mode === 'pan') pan(-dx, dy); else orbit(dx, dy);
      state.moved = true;
      requestFrame();
    });
    // The frames of a drag take their opacity from the passes (no optical-depth pass per camera:
    // docs/service.md); the frame at its end, the scene's own.
    window.addEventListener('mouseup', () => {
      if (last && state.moved) { state.moved = false; requestFrame(); }
      last = null;
    });
    img.addEventListener('wheel', (e) => { e.preventDefault(); zoom(Math.sign(e.deltaY)); requestFrame(); }, { passive: false });
    $('reset').addEventListener('click', () => { state.camera = initialCamera(); requestFrame(); });
  }

  const initialCamera = () => JSON.parse(JSON.stringify(state.info.scene.camera || fittedCamera(state.info.mesh.bounds)));

  function request() {
    return {
      camera: state.camera,
      transfer_function: state.tf,
      render: { passes: state.passes, seed: state.seed, ...(state.moved ? { opacity: 'passes' } : {}) },
    };
  }

  function showFrame(f) {
    state.frames++;
    if (f.image) $('image').src = f.image;
    const s = `passes ${f.passes}/${f.passes_asked}  E≈${Number(f.estimated_error).toFixed(3)}  ${(f.seconds * 1000).toFixed(0)} ms`;
    $('status').textContent = (f.final ? (f.cancelled ? 'cancelled: ' : 'done: ') : 'refining: ') + s;
    if (f.final && f.timings) {  // the slowest rank's seconds per stage
      const t = f.timings, lines = Object.entries(t.stages_seconds).map(([k, v]) => `${k.padEnd(20)} ${(v.max * 1000).toFixed(1)} ms`);
      lines.push(`frame                ${(t.frame_seconds * 1000).toFixed(1)} ms`,
                 `particles            ${t.particles}`, `estimated error (E)  ${Number(t.estimated_error).toFixed(3)}`);
      $('timings').textContent = lines.join('\n');
    }
  }

  // Streams the current settings' frame; the frame before it is cancelled (its fetch aborted, and
  // the server stops it at its next batch since this client's newer request arrived).
  let pending = false;
  function requestFrame() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; stream(); });
  }

  async function stream() {
    if (controller) controller.abort();
    controller = new AbortController();
    const mine = controller, body = request(), n = ++state.requests;
    state.lastRequest = JSON.parse(JSON.stringify(body));
    state.converged = false;
    try {
      const res = await fetch('/stream?client=' + client, {
        method: 'POST', body: JSON.stringify(body), signal: mine.signal,
        headers: headers({ 'Content-Type': 'application/json' }),
      });
      if (!res.ok) {
        const e = await res.json();
        state.error = e.error;
        $('status').textContent = 'error: ' + e.error;
        return;
      }
      const reader = res.body.getReader(), decoder = new TextDecoder();
      let text = '';
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        text += decoder.decode(value, { stream: true });
        let end;
        while ((end = text.indexOf('\n\n')) >= 0) {
          const event = text.slice(0, end);
          text = text.slice(end + 2);
          const data = event.split('\n').filter((l) => l.startsWith('data: ')).map((l) => l.slice(6)).join('\n');
          if (!data) continue;
          const f = JSON.parse(data);
          if (mine !== controller) return;
          if (f.error) { state.error = f.error; $('status').textContent = 'error: ' + f.error; }
          showFrame(f);
          if (f.final) {
            await new Promise((ok) => { const img = $('image'); img.complete ? ok() : (img.onload = ok); });
            state.final = f;
            state.finalRequest = n;
            state.converged = !f.cancelled && !f.error;
          }
        }
      }
    } catch (e) {
      if (e.name !== 'AbortError') $('status').textContent = 'error: ' + e;
    }
  }

  async function start() {
    const get = async (path) => (await fetch(path, { headers: headers() })).json();
    state.info = await get('/info');
    state.histogram = await get('/histogram');
    const scene = state.info.scene;
    state.camera = initialCamera();
    state.tf = JSON.parse(JSON.stringify(scene.transfer_function));
    scenePoints = state.tf.Points.slice();
    state.passes = (scene.render && scene.render.passes) || 100;
    state.seed = (scene.render && scene.render.seed) || 1;
    $('passes').value = state.passes;
    $('seed').value = state.seed;
    $('passes').addEventListener('change', () => { state.passes = Math.max(1, parseInt($('passes').value, 10) || 1); requestFrame(); });
    $('seed').addEventListener('change', () => { state.seed = Math.max(0, parseInt($('seed').value, 10) || 0); requestFrame(); });
    const m = state.info.mesh;
    $('mesh').textContent = `${m.cells} cells, field ${m.field.name} [${m.field.range.map((v) => v.toPrecision(4)).join(', ')}], ` +
      `${state.info.ranks} rank(s), ${state.info.device}`;
    const img = $('image');
    img.width = state.info.image.width;
    img.height = state.info.image.height;
    setupTfEditor();
    setupPresets();
    setupCamera();
    drawTf();
    requestFrame();
  }
  start().catch((e) => { $('status').textContent = 'error: ' + e; state.error = String(e); });
})();
