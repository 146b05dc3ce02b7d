/* mocapfill report: a 3D player, a gap timeline and a trajectory view of one filled take.
   Plain JavaScript and the 2D canvas: no library, nothing fetched. Copyright the mocapfill
   authors, Apache-2.0 (the package's licence). */
(function () {
  'use strict';
  const D = JSON.parse(document.getElementById('mocapfill-data').textContent);

  function decode(text, Type) {
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  const P = D.labels.length, F = D.shown, STEP = D.step, RATE = D.rate;
  const pos = decode(D.positions, Int16Array);
  const state = decode(D.state, Uint8Array);
  const sig = decode(D.sigma, Uint16Array);
  const G = {
    n: D.gaps.count, point: decode(D.gaps.point, Uint16Array), start: decode(D.gaps.start, Int32Array),
    stop: decode(D.gaps.stop, Int32Array), method: decode(D.gaps.method, Int8Array),
    reason: decode(D.gaps.reason, Uint8Array), sigma: decode(D.gaps.sigma, Uint16Array),
  };
  const PALETTE = ['#4e9bd8', '#e6a13c', '#59b36b', '#c55bb8', '#d8d04e', '#5cc6c0', '#e06060', '#9a8be0',
    '#f08cb4', '#a0c850'];
  // ---- the members' estimates, for decisions per gap (the default fill's report only) ----
  const DD = D.decide || null;
  const DM = DD ? DD.members.length : 0;
  const X = DD ? {
    decidable: decode(DD.decidable, Uint8Array), expected: decode(DD.expected, Uint16Array),
    strays: decode(DD.strays, Uint16Array), weights: decode(DD.weights, Uint8Array),
    whole: decode(DD.whole, Uint8Array), blend: decode(DD.blend, Uint16Array), tracks: decode(DD.tracks, Int16Array),
  } : null;
  // per decidable gap its row in the per-gap arrays (every decidable gap has its numbers) and,
  // where its members' tracks are in the page (decidable 2; 1: not drawn, to keep the page
  // small), where they begin: each member's estimate at the shown frames inside the gap, gap
  // after gap, member after member
  const rowOf = new Int32Array(G.n).fill(-1), trackAt = new Float64Array(G.n).fill(-1);
  if (X) {
    let at = 0;
    for (let i = 0, r = 0; i < G.n; i++) {
      if (!X.decidable[i]) continue;
      rowOf[i] = r++;
      if (X.decidable[i] !== 2) continue;
      trackAt[i] = at;
      at += (Math.ceil(G.stop[i] / STEP) - Math.ceil(G.start[i] / STEP)) * 3 * DM;
    }
  }
  const choices = new Map();  // gap: 'unfilled' or a member (a gap not here keeps the blend)
  const LEFT_COLOUR = '#8a8f99';
  const OBSERVED_COLOUR = '#d5d9e0';
  const methodColour = (m) => m < 0 ? LEFT_COLOUR : PALETTE[m % PALETTE.length];
  const memberColour = (name) => {  // a member's colour: its method's where it filled some gap
    const k = D.methods.indexOf(name);
    return k >= 0 ? methodColour(k) : PALETTE[(D.methods.length + DD.members.indexOf(name)) % PALETTE.length];
  };
  // what gap i's bar shows: a decision, else what filled it
  const gapColour = (i) => {
    const c = choices.get(i);
    return c === undefined ? methodColour(G.method[i]) : c === 'unfilled' ? LEFT_COLOUR : memberColour(c);
  };
  const gapLeft = (i) => choices.has(i) ? choices.get(i) === 'unfilled' : G.method[i] < 0;

  // ---- positions in a y-up view frame ------------------------------------------------
  function world(f, p) {
    const k = (f * P + p) * 3;
    if (pos[k] === -32768) return null;
    const x = D.origin[0] + (pos[k] + D.offset) * D.quantum, y = D.origin[1] + (pos[k + 1] + D.offset) * D.quantum,
      z = D.origin[2] + (pos[k + 2] + D.offset) * D.quantum;
    return D.up === 2 ? [x, z, -y] : [x, y, z];
  }
  const sigmaAt = (f, p) => { const s = sig[f * P + p]; return s === 65535 ? NaN : s / 10; };
  // σ colours: green at 5 mm or less, yellow at 20, red at 50 or more (log scale)
  function sigmaColour(s) {
    if (!isFinite(s)) return '#b07cff';
    const t = Math.max(0, Math.min(1, Math.log(Math.max(s, 5) / 5) / Math.log(10)));
    const r = t < 0.6 ? Math.round(80 + 175 * t / 0.6) : 255;
    const g = t < 0.6 ? 220 : Math.round(220 - 180 * (t - 0.6) / 0.4);
    return `rgb(${r},${g},70)`;
  }

  // the floor, and the body's size (the median over frames of its largest extent) that the
  // camera and the grid scale to: takes come in mm, in cm read as mm, in a skeleton's units
  let floorY = Infinity;
  const extents = [];
  for (let f = 0; f < F; f += Math.max(1, Math.floor(F / 200))) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let p = 0; p < P; p++) {
      const w = world(f, p);
      if (!w) continue;
      if (w[1] < floorY) floorY = w[1];
      for (let a = 0; a < 3; a++) { lo[a] = Math.min(lo[a], w[a]); hi[a] = Math.max(hi[a], w[a]); }
    }
    const e = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    if (isFinite(e) && e > 0) extents.push(e);
  }
  if (!isFinite(floorY)) floorY = 0;
  extents.sort((a, b) => a - b);
  const SIZE = extents.length ? extents[Math.floor(extents.length / 2)] : 1700;
  const GRID = (() => {  // a round spacing near a third of the body's size
    const raw = SIZE / 3, ten = Math.pow(10, Math.floor(Math.log10(raw)));
    return [1, 2, 5, 10].map((k) => k * ten).reduce((a, b) => Math.abs(b - raw) < Math.abs(a - raw) ? b : a);
  })();

  // ---- state ---------------------------------------------------------------------------
  const view = { az: 0.6, el: 0.3, dist: 1.9 * SIZE, follow: true, target: [0, 900, 0] };
  let cur = 0, playing = false, speed = 1, selected = -1, selectedGap = -1, lastTime = null;

  const canvas = document.getElementById('player');
  const ctx = canvas.getContext('2d');
  const scrub = document.getElementById('scrub');
  const playButton = document.getElementById('play');
  const frameLabel = document.getElementById('frame-label');
  scrub.max = String(Math.max(0, F - 1));

  function centroid(f) {
    let n = 0; const c = [0, 0, 0];
    for (let p = 0; p < P; p++) {
      const w = world(f, p);
      if (w) { c[0] += w[0]; c[1] += w[1]; c[2] += w[2]; n++; }
    }
    return n ? [c[0] / n, c[1] / n, c[2] / n] : null;
  }
  const start = centroid(0) || [0, 900, 0];
  view.target = start.slice();

  function camera(width, height) {
    const t = view.target, ce = Math.cos(view.el);
    const eye = [t[0] + view.dist * ce * Math.sin(view.az), t[1] + view.dist * Math.sin(view.el),
      t[2] + view.dist * ce * Math.cos(view.az)];
    const fw = norm([t[0] - eye[0], t[1] - eye[1], t[2] - eye[2]]);
    const right = norm(cross(fw, [0, 1, 0]));
    const up = cross(right, fw);
    const focal = 0.9 * Math.min(width, height);
    return (w) => {
      const r = [w[0] - eye[0], w[1] - eye[1], w[2] - eye[2]];
      const z = dot(r, fw);
      if (z < 0.005 * SIZE) return null;
      return [width / 2 + focal * dot(r, right) / z, height / 2 - focal * dot(r, up) / z, z];
    };
  }
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; };

  function resize(c) {
    const r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; return true; }
    return false;
  }

  function drawPlayer() {
    resize(canvas);
    const W = canvas.width, H = canvas.height;
    ctx.fillStyle = '#16191f';
    ctx.fillRect(0, 0, W, H);
    if (view.follow) {
      const c = centroid(cur);
      if (c) view.target = [c[0], c[1], c[2]];
    }
    const project = camera(W, H);
    // the floor: a grid about the target, spaced to the body's size
    ctx.strokeStyle = '#2c313b'; ctx.lineWidth = 1;
    const gx = Math.round(view.target[0] / GRID) * GRID, gz = Math.round(view.target[2] / GRID) * GRID;
    for (let i = -6; i <= 6; i++) {
      line(project([gx + i * GRID, floorY, gz - 6 * GRID]), project([gx + i * GRID, floorY, gz + 6 * GRID]));
      line(project([gx - 6 * GRID, floorY, gz + i * GRID]), project([gx + 6 * GRID, floorY, gz + i * GRID]));
    }
    const screen = new Array(P);
    for (let p = 0; p < P; p++) { const w = world(cur, p); screen[p] = w ? project(w) : null; }
    ctx.strokeStyle = '#6b7280'; ctx.lineWidth = 1.5 * (window.devicePixelRatio || 1);
    for (const [a, b] of D.segments) line(screen[a], screen[b]);
    const radius = 4 * (window.devicePixelRatio || 1);
    const order = [...Array(P).keys()].filter((p) => screen[p]).sort((a, b) => screen[b][2] - screen[a][2]);
    for (const p of order) {
      const s = screen[p], st = state[cur * P + p];
      ctx.beginPath();
      ctx.arc(s[0], s[1], st === 1 ? radius * 1.3 : radius, 0, 2 * Math.PI);
      ctx.fillStyle = st === 1 ? sigmaColour(sigmaAt(cur, p)) : OBSERVED_COLOUR;
      ctx.fill();
      if (p === selected) { ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 2; ctx.stroke(); }
    }
    const frame = D.first_frame + cur * STEP;
    frameLabel.textContent = `frame ${frame} · ${(cur * STEP / RATE).toFixed(2)} s`;
    scrub.value = String(cur);
  }
  function line(a, b) {
    if (!a || !b) return;
    ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
  }

  // ---- playback ------------------------------------------------------------------------
  let exact = 0;
  function tick(t) {
    if (playing) {
      if (lastTime !== null) {
        exact += (t - lastTime) / 1000 * RATE * speed / STEP;
        if (exact >= F) exact = 0;
        cur = Math.floor(exact);
      }
      lastTime = t;
    }
    drawPlayer();
    drawCursor();
    drawTrajectory();
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on; lastTime = null; exact = cur;
    playButton.textContent = on ? 'pause' : 'play';
  }
  function setFrame(f) { cur = Math.max(0, Math.min(F - 1, Math.round(f))); exact = cur; }
  playButton.addEventListener('click', () => setPlaying(!playing));
  scrub.addEventListener('input', () => { setFrame(Number(scrub.value)); });
  document.getElementById('speed').addEventListener('change', (e) => { speed = Number(e.target.value); });
  document.getElementById('follow').addEventListener('change', (e) => { view.follow = e.target.checked; });
  document.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
    if (e.key === ' ') { setPlaying(!playing); e.preventDefault(); }
    if (e.key === 'ArrowRight') setFrame(cur + 1);
    if (e.key === 'ArrowLeft') setFrame(cur - 1);
  });
  let drag = null;
  canvas.addEventListener('mousedown', (e) => { drag = [e.clientX, e.clientY, view.az, view.el]; });
  window.addEventListener('mouseup', () => { drag = null; });
  window.addEventListener('mousemove', (e) => {
    if (!drag) return;
    view.az = drag[2] - (e.clientX - drag[0]) * 0.01;
    view.el = Math.max(-1.4, Math.min(1.4, drag[3] + (e.clientY - drag[1]) * 0.01));
  });
  canvas.addEventListener('wheel', (e) => {
    view.dist = Math.max(0.2 * SIZE, Math.min(40 * SIZE, view.dist * Math.exp(e.deltaY * 0.001)));
    e.preventDefault();
  }, { passive: false });

  // ---- timeline ------------------------------------------------------------------------
  const timeline = document.getElementById('timeline');
  const cursorCanvas = document.getElementById('timeline-cursor');
  const LABEL_W = 96;
  const rowH = Math.max(5, Math.min(14, Math.floor(640 / Math.max(P, 1))));
  const rowStart = new Int32Array(P + 1);  // the gaps come sorted by point, then start
  for (let i = 0, p = 0; p <= P; p++) {
    while (i < G.n && G.point[i] < p) i++;
    rowStart[p] = i;
  }
  function timelineGeometry() {
    const dpr = window.devicePixelRatio || 1;
    return { dpr, left: LABEL_W * dpr, width: timeline.width - LABEL_W * dpr, row: rowH * dpr };
  }
  function drawTimeline() {
    timeline.style.height = cursorCanvas.style.height = `${rowH * P + 2}px`;
    resize(timeline); resize(cursorCanvas);
    const c = timeline.getContext('2d'), g = timelineGeometry();
    c.fillStyle = '#1d2129'; c.fillRect(0, 0, timeline.width, timeline.height);
    c.font = `${Math.min(11, rowH - 1) * g.dpr}px sans-serif`; c.textBaseline = 'middle';
    for (let p = 0; p < P; p++) {
      const y = p * g.row;
      if (p % 2) { c.fillStyle = '#22262f'; c.fillRect(g.left, y, g.width, g.row); }
      c.fillStyle = '#aab0bc';
      if (rowH >= 7) c.fillText(D.labels[p].split(':').pop(), 4 * g.dpr, y + g.row / 2);
      for (let i = rowStart[p]; i < rowStart[p + 1]; i++) {
        const x0 = g.left + G.start[i] / D.frames * g.width, x1 = g.left + G.stop[i] / D.frames * g.width;
        c.fillStyle = gapColour(i);
        c.fillRect(x0, y + 1, Math.max(1, x1 - x0), g.row - 2);
        if (choices.has(i)) {  // decided: a white line along its top
          c.fillStyle = '#ffffff'; c.fillRect(x0, y, Math.max(1, x1 - x0), Math.max(1, g.dpr));
        }
        if (gapLeft(i) && x1 - x0 > 4) {  // left: hatched
          c.strokeStyle = '#1d2129'; c.lineWidth = 1;
          for (let x = x0; x < x1; x += 5 * g.dpr) { c.beginPath(); c.moveTo(x, y + g.row - 1); c.lineTo(x + g.row - 2, y + 1); c.stroke(); }
        }
      }
    }
  }
  function drawCursor() {
    const c = cursorCanvas.getContext('2d'), g = timelineGeometry();
    c.clearRect(0, 0, cursorCanvas.width, cursorCanvas.height);
    const x = g.left + cur * STEP / D.frames * g.width;
    c.fillStyle = '#ffffff'; c.fillRect(x - g.dpr, 0, 2 * g.dpr, cursorCanvas.height);
    if (selectedGap >= 0) {
      const i = selectedGap, y = G.point[i] * g.row;
      const x0 = g.left + G.start[i] / D.frames * g.width, x1 = g.left + G.stop[i] / D.frames * g.width;
      c.strokeStyle = '#ffffff'; c.lineWidth = 2 * g.dpr;
      c.strokeRect(x0 - 2 * g.dpr, y, Math.max(1, x1 - x0) + 4 * g.dpr, g.row);
    }
  }
  function gapAt(clientX, clientY) {
    const r = cursorCanvas.getBoundingClientRect(), g = timelineGeometry();
    const p = Math.floor((clientY - r.top) * g.dpr / g.row);
    if (p < 0 || p >= P) return -1;
    const x = (clientX - r.left) * g.dpr;
    const slack = 3 * g.dpr / g.width * D.frames;
    const frame = (x - g.left) / g.width * D.frames;
    let best = -1, bestDistance = Infinity;
    for (let i = rowStart[p]; i < rowStart[p + 1]; i++) {  // nearest bar within a few pixels
      const d = frame < G.start[i] ? G.start[i] - frame : frame >= G.stop[i] ? frame - G.stop[i] : 0;
      if (d <= slack && d < bestDistance) { best = i; bestDistance = d; }
      if (G.start[i] > frame + slack) break;
    }
    return best;
  }
  cursorCanvas.addEventListener('click', (e) => {
    const i = gapAt(e.clientX, e.clientY);
    if (i >= 0) { selectGap(i); return; }
    const r = cursorCanvas.getBoundingClientRect(), g = timelineGeometry();
    const x = (e.clientX - r.left) * g.dpr - g.left;
    if (x >= 0) setFrame(x / g.width * D.frames / STEP);
  });
  cursorCanvas.addEventListener('mousemove', (e) => {
    const i = gapAt(e.clientX, e.clientY);
    cursorCanvas.title = i < 0 ? '' : gapText(i);
  });
  function gapText(i) {
    const a = D.first_frame + G.start[i], b = D.first_frame + G.stop[i] - 1, n = G.stop[i] - G.start[i];
    const label = D.labels[G.point[i]];
    if (G.method[i] < 0) return `${label}: frames ${a}-${b} (${n} frames, ${(n / RATE).toFixed(2)} s) left: ${D.reasons[G.reason[i]]}`;
    const s = G.sigma[i] === 65535 ? '' : `, σ up to ${(G.sigma[i] / 10).toFixed(1)} mm`;
    const c = choices.get(i), decided = c === undefined ? '' : c === 'unfilled' ? '; decided: leave it unfilled'
      : `; decided: ${c}'s estimate`;
    return `${label}: frames ${a}-${b} (${n} frames, ${(n / RATE).toFixed(2)} s) filled by ${D.methods[G.method[i]]}${s}${decided}`;
  }
  // the first shown frame inside gap i (a decimated take shows every STEP-th frame; a gap
  // shorter than that may hold none, and then the one before it)
  function gapFrame(i) {
    const f = Math.ceil(G.start[i] / STEP);
    return f * STEP < G.stop[i] ? f : Math.floor(G.start[i] / STEP);
  }
  function selectGap(i) {
    setPlaying(false);
    selectedGap = i; selected = G.point[i];
    setFrame(gapFrame(i));
    document.getElementById('trajectory-panel').hidden = false;
    document.getElementById('trajectory-title').textContent = gapText(i);
    showDecide(i);
  }

  // ---- trajectory ----------------------------------------------------------------------
  const trajectory = document.getElementById('trajectory');
  const AXES = ['x', 'y', 'z'], AXIS_COLOURS = ['#ef7b6b', '#7fd07a', '#74a9f0'];
  function drawTrajectory() {
    if (selectedGap < 0) return;
    resize(trajectory);
    const c = trajectory.getContext('2d'), W = trajectory.width, H = trajectory.height;
    const dpr = window.devicePixelRatio || 1;
    c.fillStyle = '#1d2129'; c.fillRect(0, 0, W, H);
    const i = selectedGap, p = G.point[i];
    const a = G.start[i] / STEP, b = G.stop[i] / STEP;
    const pad = Math.max(RATE / STEP, b - a);
    const f0 = Math.max(0, Math.floor(a - pad)), f1 = Math.min(F - 1, Math.ceil(b + pad));
    const left = 46 * dpr, width = W - left - 8 * dpr, strip = H / 3;
    const xOf = (f) => left + (f - f0) / Math.max(1, f1 - f0) * width;
    for (let axis = 0; axis < 3; axis++) {
      // the file's own axes (not the view's): x, y, z as stored
      const value = (f) => { const k = (f * P + p) * 3 + axis; return pos[k] === -32768 ? NaN : D.origin[axis] + (pos[k] + D.offset) * D.quantum; };
      let lo = Infinity, hi = -Infinity;
      for (let f = f0; f <= f1; f++) {
        const v = value(f); if (!isFinite(v)) continue;
        const s = state[f * P + p] === 1 ? 2 * sigmaAt(f, p) : 0, e = isFinite(s) ? s : 0;
        lo = Math.min(lo, v - e); hi = Math.max(hi, v + e);
      }
      const shownMembers = memberTracks(i, axis);
      for (const [, values] of shownMembers) {
        for (const v of values) if (isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
      if (!isFinite(lo)) continue;
      const margin = Math.max(5, (hi - lo) * 0.08);
      lo -= margin; hi += margin;
      const y0 = axis * strip;
      const yOf = (v) => y0 + strip - 4 * dpr - (v - lo) / (hi - lo) * (strip - 8 * dpr);
      c.fillStyle = '#aab0bc'; c.font = `${11 * dpr}px sans-serif`; c.textBaseline = 'top';
      c.fillText(`${AXES[axis]} (mm)`, 4 * dpr, y0 + 4 * dpr);
      c.fillText(hi.toFixed(0), 4 * dpr, y0 + 18 * dpr);
      c.textBaseline = 'bottom'; c.fillText(lo.toFixed(0), 4 * dpr, y0 + strip - 2 * dpr);
      // the ±2σ band over the filled samples
      c.fillStyle = 'rgba(255, 210, 90, 0.28)';
      for (let f = f0; f < f1; f++) {
        if (state[f * P + p] !== 1 || state[(f + 1) * P + p] !== 1) continue;
        const s0 = 2 * sigmaAt(f, p), s1 = 2 * sigmaAt(f + 1, p), v0 = value(f), v1 = value(f + 1);
        if (!isFinite(s0) || !isFinite(s1)) continue;
        c.beginPath();
        c.moveTo(xOf(f), yOf(v0 + s0)); c.lineTo(xOf(f + 1), yOf(v1 + s1));
        c.lineTo(xOf(f + 1), yOf(v1 - s1)); c.lineTo(xOf(f), yOf(v0 - s0)); c.closePath(); c.fill();
      }
      for (const filledPart of [false, true]) {
        c.strokeStyle = AXIS_COLOURS[axis]; c.lineWidth = (filledPart ? 2 : 1.5) * dpr;
        c.setLineDash(filledPart ? [5 * dpr, 3 * dpr] : []);
        c.beginPath();
        let open = false;
        for (let f = f0; f <= f1; f++) {
          const st = state[f * P + p], v = value(f);
          const on = isFinite(v) && (filledPart ? st === 1 : st === 0);
          const joins = filledPart && isFinite(v) && st === 0 && open;  // a filled run ends on a seen sample
          if (on || joins) { if (open) c.lineTo(xOf(f), yOf(v)); else c.moveTo(xOf(f), yOf(v)); open = on; } else open = false;
        }
        c.stroke();
      }
      c.setLineDash([]);
      // the members' own estimates over the gap, the chosen one thick
      const chosen = choices.get(i), first = Math.ceil(G.start[i] / STEP);
      for (const [name, values] of shownMembers) {
        c.strokeStyle = memberColour(name); c.lineWidth = (name === chosen ? 3 : 1) * dpr;
        c.globalAlpha = name === chosen ? 1 : 0.7;
        c.beginPath();
        values.forEach((v, j) => { if (j) c.lineTo(xOf(first + j), yOf(v)); else c.moveTo(xOf(first + j), yOf(v)); });
        if (values.length === 1) c.lineTo(xOf(first) + 2 * dpr, yOf(values[0]));
        c.stroke();
      }
      c.globalAlpha = 1;
      c.strokeStyle = '#3a404c'; c.lineWidth = 1;
      c.beginPath(); c.moveTo(left, y0 + strip); c.lineTo(W, y0 + strip); c.stroke();
    }
    const x = xOf(cur);
    if (cur >= f0 && cur <= f1) { c.fillStyle = '#ffffff'; c.fillRect(x - dpr / 2, 0, dpr, H); }
  }
  document.getElementById('trajectory-close').addEventListener('click', () => {
    document.getElementById('trajectory-panel').hidden = true; selectedGap = -1; selected = -1;
  });

  // ---- decisions per gap ---------------------------------------------------------------
  // gap i's members' estimates of one axis at the shown frames inside it: [name, values (mm)]
  // for each member that filled it whole
  function memberTracks(i, axis) {
    const r = rowOf[i];
    if (!X || r < 0 || trackAt[i] < 0) return [];
    const count = Math.ceil(G.stop[i] / STEP) - Math.ceil(G.start[i] / STEP), out = [];
    for (let m = 0; m < DM; m++) {
      if (!X.whole[r * DM + m]) continue;
      const at = trackAt[i] + m * count * 3, values = [];
      for (let j = 0; j < count; j++) {
        const q = X.tracks[at + j * 3 + axis];
        values.push(q === -32768 ? NaN : D.origin[axis] + (q + D.offset) * D.quantum);
      }
      out.push([DD.members[m], values]);
    }
    return out;
  }
  const mm = (q) => q === 65535 ? '—' : `${(q / 10).toFixed(1)} mm`;
  // whether gap i may take choice c: the blend, no fill or a member that filled it whole, where
  // it can be decided at all (its members' tracks drawn or not)
  function allowed(i, c) {
    if (!X || !X.decidable[i]) return false;
    if (c === 'blend' || c === 'unfilled') return true;
    const r = rowOf[i], m = DD.members.indexOf(c);
    return r >= 0 && m >= 0 && X.whole[r * DM + m] === 1;
  }
  function choose(i, c) {
    if (!allowed(i, c)) return false;
    if (c === 'blend') choices.delete(i); else choices.set(i, c);
    return true;
  }
  function changed() {
    drawTimeline();
    if (selectedGap >= 0) {
      document.getElementById('trajectory-title').textContent = gapText(selectedGap);
      showDecide(selectedGap);
    }
    const counts = {};
    for (const c of choices.values()) counts[c] = (counts[c] || 0) + 1;
    const parts = Object.entries(counts).sort().map(([c, n]) => c === 'unfilled' ? `${n} left unfilled` : `${n} by ${c}`);
    document.getElementById('decisions-summary').textContent = choices.size
      ? `${choices.size} of ${DD.decidable_count} gaps decided: ${parts.join(', ')}; the others keep the blend.`
      : `No gap decided: all ${DD.decidable_count} gaps the blend filled keep it.`;
  }
  function cell(text, cls) {
    const td = document.createElement('td');
    td.textContent = text;
    if (cls) td.className = cls;
    return td;
  }
  function showDecide(i) {
    const panel = document.getElementById('decide-panel');
    if (!X) { panel.hidden = true; return; }
    panel.hidden = false;
    const table = document.getElementById('decide-table'), note = document.getElementById('decide-note');
    const current = choices.get(i) || 'blend', r = rowOf[i], rows = [];
    const head = document.createElement('tr');
    for (const h of ['choice', 'weight', 'expected error', 'strays from the others']) {
      const th = document.createElement('th'); th.textContent = h; head.append(th);
    }
    rows.push(head);
    const option = (value, colour, label, cells, enabled) => {
      const tr = document.createElement('tr'), td = document.createElement('td');
      const input = document.createElement('input'), lab = document.createElement('label');
      input.type = 'radio'; input.name = 'decide-choice'; input.value = value; input.dataset.choice = value;
      input.checked = value === current; input.disabled = !enabled;
      input.addEventListener('change', () => { if (choose(i, value)) changed(); });
      lab.append(input, colour ? swatch(colour, value === 'unfilled') : '', document.createTextNode(label));
      td.append(lab); tr.append(td, ...cells);
      if (!enabled) tr.className = 'disabled';
      rows.push(tr);
    };
    if (!X.decidable[i]) {
      table.replaceChildren();
      note.textContent = 'The fill left this gap (or held it): there is nothing to decide.';
      document.getElementById('decide-marker').disabled = document.getElementById('decide-longer').disabled = true;
      return;
    }
    document.getElementById('decide-marker').disabled = document.getElementById('decide-longer').disabled = false;
    option('blend', methodColour(G.method[i]), 'the blend (the default)',
      [cell(''), cell(r >= 0 ? mm(X.blend[r]) : '', 'number'), cell('')], true);
    if (r >= 0) {
      const order = [...Array(DM).keys()].sort((a, b) => X.expected[r * DM + a] - X.expected[r * DM + b]);
      for (const m of order) {
        const k = r * DM + m, whole = X.whole[k] === 1;
        option(DD.members[m], memberColour(DD.members[m]), DD.members[m],
          [cell(whole ? `${(X.weights[k] / 2).toFixed(1)} %` : 'did not fill it whole', 'number'),
            cell(whole ? mm(X.expected[k]) : '', 'number'), cell(whole ? mm(X.strays[k]) : '', 'number')], whole);
      }
    }
    option('unfilled', LEFT_COLOUR, 'leave it unfilled', [cell(''), cell(''), cell('')], true);
    table.replaceChildren(...rows);
    note.textContent = X.decidable[i] === 2 ? '' : 'The members\' tracks of this gap are not drawn, to keep the ' +
      `page small (its size budget keeps the longest gaps' ones${DD.min_length ? `: ${DD.min_length} frames and ` +
      'longer' : ''}); a member ` +
      'can still be chosen: fill --decisions computes its estimate again.';
  }
  // gap i's choice for every gap that passes test (the gaps that cannot take it are skipped)
  function chooseMany(i, test) {
    const c = choices.get(i) || 'blend';
    let set = 0, skipped = 0;
    for (let k = 0; k < G.n; k++) {
      if (!X.decidable[k] || !test(k)) continue;
      if (choose(k, c)) set++; else skipped++;
    }
    changed();
    document.getElementById('decide-note').textContent = `${c === 'blend' ? 'the blend' : c === 'unfilled' ?
      'no fill' : c}: ${set} gaps` + (skipped ? `; ${skipped} skipped (${c} did not fill them whole)` : '');
    return set;
  }
  function decisions() {
    const gaps = [...choices.keys()].sort((a, b) => a - b).map((i) => ({
      marker: D.labels[G.point[i]], point: DD.points[G.point[i]], first: D.first_frame + G.start[i],
      last: D.first_frame + G.stop[i] - 1,
      choice: choices.get(i),
    }));
    return { format: 'mocapfill-decisions', version: 2, mocapfill: DD.mocapfill, take: DD.fingerprint, file: DD.file,
      fill: DD.fill, gaps };
  }
  const exportName = () => `${(DD.file || 'take').replace(/\.[^.]*$/, '') || 'take'}.decisions.json`;
  function exportDecisions() {
    const text = JSON.stringify(decisions(), null, 1) + '\n';
    document.getElementById('decisions-json').textContent = text;
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([text], { type: 'application/json' }));
    a.download = exportName();
    document.body.append(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    return text;
  }
  if (X) {
    document.getElementById('decisions-panel').hidden = false;
    document.getElementById('decisions-name').textContent = exportName();
    document.getElementById('decisions-export').addEventListener('click', exportDecisions);
    document.getElementById('decisions-clear').addEventListener('click', () => { choices.clear(); changed(); });
    document.getElementById('decide-marker').addEventListener('click', () => {
      if (selectedGap >= 0) chooseMany(selectedGap, (k) => G.point[k] === G.point[selectedGap]);
    });
    document.getElementById('decide-longer').addEventListener('click', () => {
      const n = Number(document.getElementById('decide-length').value) || 0;
      if (selectedGap >= 0) chooseMany(selectedGap, (k) => G.stop[k] - G.start[k] > n);
    });
  }

  // ---- summary -------------------------------------------------------------------------
  // Every string here may come from a file (labels, method names, notes): the DOM is built
  // with createElement and text nodes only, never from markup, so that none of it is read as HTML.
  function swatch(colour, hatched) {
    const span = document.createElement('span');
    span.className = hatched ? 'swatch hatched' : 'swatch';
    span.style.background = colour;
    return span;
  }
  // a list of (swatch, text) items separated by wide spaces, as nodes
  function swatches(items) {
    const out = [];
    items.forEach(([colour, text, hatched], k) => {
      if (k) out.push(document.createTextNode(' \u00a0 '));
      out.push(swatch(colour, hatched), document.createTextNode(text));
    });
    return out;
  }
  function summary() {
    const s = D.summary, rows = [];
    const shares = swatches(Object.entries(s.shares).map(([m, v]) => {
      const k = D.methods.indexOf(m);
      return [methodColour(k < 0 ? 0 : k), `${m} ${(100 * v).toFixed(0)} %`];
    }));
    rows.push(['filled by', [document.createTextNode(`${s.method}${shares.length ? ': ' : ''}`), ...shares]]);
    rows.push(['samples filled', `${s.filled_samples} of ${s.missing_samples} missing`]);
    rows.push(['gaps', `${s.gaps} in ${s.markers} markers; ${s.gaps_left} left` +
      (s.gaps_left ? ' (' + Object.entries(s.left_reasons).map(([r, n]) => `${n} ${r}`).join('; ') + ')' : '')]);
    rows.push(['segments', s.marker_set]);
    if (s.sigma_median_mm !== null) rows.push(['median σ', `${s.sigma_median_mm} mm (the scale of a filled sample's 3D error)`]);
    for (const note of s.notes) rows.push(['', note]);
    if (s.decimated) rows.push(['display', `every ${STEP}th frame (the gaps and the file are whole)`]);
    const table = document.getElementById('summary');
    table.replaceChildren(...rows.map(([k, v]) => {
      const tr = document.createElement('tr'), th = document.createElement('th'), td = document.createElement('td');
      th.textContent = k;
      if (typeof v === 'string') td.textContent = v; else td.replaceChildren(...v);
      tr.append(th, td);
      return tr;
    }));
    const legend = D.methods.map((m, k) => [methodColour(k), m]);
    legend.push([LEFT_COLOUR, 'left', true]);
    document.getElementById('legend').replaceChildren(...swatches(legend));
  }

  window.mocapfillReport = {
    frame: () => cur, frames: () => F, step: () => STEP, playing: () => playing, setFrame,
    selectedGap: () => selectedGap, gapCount: () => G.n, select: selectGap,
    gapStartFrame: (i) => gapFrame(i),
    gapPoint: (i) => {  // the client coordinates of a point on gap i's bar
      const r = cursorCanvas.getBoundingClientRect(), g = timelineGeometry();
      const mid = (G.start[i] + G.stop[i]) / 2 / D.frames * g.width + g.left;
      return [r.left + mid / g.dpr, r.top + (G.point[i] + 0.5) * g.row / g.dpr];
    },
    gap: (i) => ({ point: G.point[i], start: G.start[i], stop: G.stop[i], label: D.labels[G.point[i]] }),
    decidable: (i) => X ? X.decidable[i] : 0, choice: (i) => choices.get(i) || 'blend',
    choose: (i, c) => { const ok = choose(i, c); changed(); return ok; },
    members: (i) => !X || rowOf[i] < 0 ? [] : DD.members.filter((m, k) => X.whole[rowOf[i] * DM + k] === 1),
    decisions: () => JSON.stringify(decisions()),
    longestGap: (filled) => {  // the longest gap (filled: true, only those filled; false, only those left)
      let best = -1, n = -1;
      for (let i = 0; i < G.n; i++) {
        const l = G.stop[i] - G.start[i];
        if (l > n && (filled === undefined || filled === G.method[i] >= 0)) { n = l; best = i; }
      }
      return best;
    },
  };
  summary();
  drawTimeline();
  if (X) changed();
  window.addEventListener('resize', drawTimeline);
  requestAnimationFrame(tick);
})();
