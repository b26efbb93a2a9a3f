// wallfollow replay: the page. Reads the packed run (decode.js), draws the
// arena, robots, trails, detections, IR and the mode strip on canvases, and
// exposes a read-only test API as window.wallfollowReplay.
'use strict';

(function () {
  const T0 = performance.now();
  const PROV_COLORS = {
    direct: '#1f1f1f',
    wall: '#ff00ff',
    corner: '#8000ff',
    body: '#e0a000',
    unknown: '#8c8c8c',
  };
  const MODE_COLORS = {
    wall_follow: '#2e7d32',
    wall_lost: '#9e9d24',
    tracking: '#1565c0',
    avoiding: '#c62828',
    target_lost: '#ef6c00',
    braitenberg: '#6a1b9a',
    no_sensors: '#616161',
  };
  const EXTRA = ['#00838f', '#ad1457', '#4e342e', '#283593', '#558b2f', '#f9a825'];
  const FADE_MS = 10000;
  const $ = (id) => document.getElementById(id);

  function modeColor(name, k) {
    return MODE_COLORS[name] || EXTRA[k % EXTRA.length];
  }

  function rgb(c) {
    return 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')';
  }

  function fmt(v) {
    if (typeof v !== 'number') return String(v);
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(3) : v.toPrecision(4);
  }

  async function inflate(bytes) {
    if (typeof DecompressionStream === 'undefined') {
      throw new Error('this browser has no DecompressionStream: use a current Chromium, Firefox or Safari');
    }
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  function fail(e) {
    const l = $('loading');
    l.textContent = 'This replay cannot be shown: ' + (e && e.message ? e.message : e);
    l.className = 'error';
    window.wallfollowReplayError = String(e && e.message ? e.message : e);
    console.error(e);
  }

  async function start() {
    const meta = JSON.parse($('wf-meta').textContent);
    const bytes = await inflate(base64ToBytes($('wf-data').textContent));
    const run = buildRun(meta, bytes);
    new Replay(run).show();
  }

  function Replay(run) {
    this.run = run;
    this.meta = run.meta;
    this.world = run.meta.world;
    const range = timeRangeMs(run);
    this.t0 = range[0];
    this.t1 = range[1];
    this.t = this.t0;
    this.dtMs = Math.max(1, Math.round(this.world.dt_s * 1000));
    this.playing = false;
    this.speed = 1;
    this.trail = 'fading';
    this.selected = this.defaultSelection();
    this.view = null; // {s, ox, oy}: page px = ox + s * x, oy - s * y
    this.dirty = true;
    this.frameTimes = [];
    this.lastFrame = null;
    this.framesDrawn = 0;
    this.modeRuns = run.robots.map((_, i) => modeRuns(run, i));
  }

  // the first robot with detections (a follower), else the first
  Replay.prototype.defaultSelection = function () {
    const rs = this.run.robots;
    for (let i = 0; i < rs.length; i++) if (rs[i].dets > 0 && rs[i].controller === 'track') return i;
    for (let i = 0; i < rs.length; i++) if (rs[i].dets > 0) return i;
    return 0;
  };

  Replay.prototype.show = function () {
    const w = this.world;
    document.title = w.scenario + ' - wallfollow replay';
    $('title').textContent = w.scenario;
    const src = this.meta.ground_truth ? 'simulation (ground truth)' : 'robots (odometry, no provenance)';
    $('ident').textContent =
      'seed ' + w.seed + ' \u00b7 ' + src + ' \u00b7 ' + this.run.robots.length + ' robots \u00b7 run by wallfollow ' +
      w.wallfollow_version + ' \u00b7 viewer ' + this.meta.viewer_version;
    $('loading').hidden = true;
    $('main').hidden = false;
    $('foot').hidden = false;
    this.buildLegend();
    this.buildRobots();
    this.buildMetrics();
    this.bind();
    this.resize();
    this.fit();
    const slider = $('time');
    slider.min = '0';
    slider.max = String(this.t1 - this.t0);
    slider.step = String(this.dtMs);
    this.seek(this.t0);
    this.exposeApi();
    const loop = (now) => {
      this.frame(now);
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  };

  Replay.prototype.buildLegend = function () {
    const kinds = this.meta.ground_truth ? ['direct', 'wall', 'corner', 'body'] : ['unknown'];
    const lg = $('legend');
    lg.textContent = 'detections of the selected robot:';
    for (const k of kinds) {
      const i = document.createElement('i');
      i.style.background = PROV_COLORS[k];
      lg.appendChild(i);
      lg.appendChild(document.createTextNode(k === 'unknown' ? 'reported' : k));
    }
    lg.appendChild(document.createTextNode(' \u00b7 thick: steered on'));
  };

  Replay.prototype.buildRobots = function () {
    const tb = $('robots');
    tb.textContent = '';
    this.modeCells = [];
    this.robotRows = [];
    this.run.robots.forEach((r, i) => {
      const tr = document.createElement('tr');
      tr.dataset.robot = String(i);
      const sw = document.createElement('span');
      sw.className = 'sw';
      sw.style.background = rgb(r.color);
      const c1 = document.createElement('td');
      c1.appendChild(sw);
      const c2 = document.createElement('td');
      c2.textContent = r.name;
      const c3 = document.createElement('td');
      c3.className = 'note';
      c3.textContent = r.controller + (r.target ? ' \u2192 ' + r.target : '');
      const c4 = document.createElement('td');
      const m = document.createElement('span');
      m.className = 'mode';
      c4.appendChild(m);
      tr.append(c1, c2, c3, c4);
      tr.addEventListener('click', () => this.select(i));
      tb.appendChild(tr);
      this.modeCells.push(m);
      this.robotRows.push(tr);
    });
  };

  // summary.json as tables: the run's scalars, then one table per robot, then the convoy
  Replay.prototype.buildMetrics = function () {
    const box = $('metrics');
    box.textContent = '';
    const s = this.meta.summary || {};
    const table = (title, obj, prefix) => {
      const h = document.createElement('h3');
      h.textContent = title;
      const t = document.createElement('table');
      const walk = (o, p) => {
        for (const k of Object.keys(o)) {
          const v = o[k];
          if (v !== null && typeof v === 'object' && !Array.isArray(v)) {
            walk(v, p + k + '.');
            continue;
          }
          const tr = document.createElement('tr');
          const a = document.createElement('td');
          a.textContent = p.slice(prefix.length) + k;
          const b = document.createElement('td');
          b.textContent = Array.isArray(v) ? v.map(fmt).join(', ') : fmt(v);
          b.dataset.key = p + k;
          if (typeof v === 'number') b.dataset.value = String(v);
          tr.append(a, b);
          t.appendChild(tr);
        }
      };
      walk(obj, prefix);
      box.append(h, t);
    };
    const top = {};
    for (const k of Object.keys(s)) if (k !== 'robots' && k !== 'convoy' && k !== 'scenario') top[k] = s[k];
    table('run', top, '');
    const robots = s.robots || {};
    for (const r of this.run.robots) if (robots[r.name]) table(r.name, robots[r.name], 'robots.' + r.name + '.');
    if (s.convoy) table('convoy', s.convoy, 'convoy.');
  };

  Replay.prototype.bind = function () {
    const cv = $('arena');
    $('play').addEventListener('click', () => this.setPlaying(!this.playing));
    $('speed').addEventListener('change', (e) => {
      this.speed = Number(e.target.value);
    });
    $('trail').addEventListener('change', (e) => {
      this.trail = e.target.value;
      this.dirty = true;
    });
    $('time').addEventListener('input', (e) => this.seek(this.t0 + Number(e.target.value)));
    window.addEventListener('resize', () => {
      this.resize();
      this.dirty = true;
    });
    document.addEventListener('keydown', (e) => {
      if (e.target && (e.target.tagName === 'SELECT' || e.target.tagName === 'INPUT') && e.key !== ' ') {
        if (e.target.id !== 'time') return;
      }
      const step = e.shiftKey ? 1000 : this.dtMs;
      if (e.key === ' ') {
        this.setPlaying(!this.playing);
      } else if (e.key === 'ArrowRight') {
        this.setPlaying(false);
        this.seek(this.t + step);
      } else if (e.key === 'ArrowLeft') {
        this.setPlaying(false);
        this.seek(this.t - step);
      } else if (e.key === 'Home') {
        this.seek(this.t0);
      } else if (e.key === 'End') {
        this.seek(this.t1);
      } else if (e.key === '+' || e.key === '=') {
        this.stepSpeed(1);
      } else if (e.key === '-') {
        this.stepSpeed(-1);
      } else {
        return;
      }
      e.preventDefault();
    });
    // zoom about the pointer, pan by dragging, click selects
    cv.addEventListener(
      'wheel',
      (e) => {
        e.preventDefault();
        const f = Math.exp(-e.deltaY * 0.0015);
        const r = cv.getBoundingClientRect();
        const px = e.clientX - r.left;
        const py = e.clientY - r.top;
        const v = this.view;
        v.ox = px - (px - v.ox) * f;
        v.oy = py - (py - v.oy) * f;
        v.s *= f;
        this.dirty = true;
      },
      { passive: false },
    );
    let drag = null;
    cv.addEventListener('pointerdown', (e) => {
      drag = { x: e.clientX, y: e.clientY, ox: this.view.ox, oy: this.view.oy, moved: false };
      cv.setPointerCapture(e.pointerId);
    });
    cv.addEventListener('pointermove', (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x;
      const dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
      if (drag.moved) {
        this.view.ox = drag.ox + dx;
        this.view.oy = drag.oy + dy;
        this.dirty = true;
      }
    });
    cv.addEventListener('pointerup', (e) => {
      if (drag && !drag.moved) {
        const r = cv.getBoundingClientRect();
        const hit = this.robotAt(e.clientX - r.left, e.clientY - r.top);
        if (hit >= 0) this.select(hit);
      }
      drag = null;
    });
    cv.addEventListener('dblclick', () => {
      this.fit();
      this.dirty = true;
    });
    const strip = $('strip');
    strip.addEventListener('click', (e) => {
      const r = strip.getBoundingClientRect();
      const f = (e.clientX - r.left) / r.width;
      this.seek(this.t0 + f * (this.t1 - this.t0));
    });
  };

  Replay.prototype.stepSpeed = function (d) {
    const sel = $('speed');
    const k = Math.min(sel.options.length - 1, Math.max(0, sel.selectedIndex + d));
    sel.selectedIndex = k;
    this.speed = Number(sel.value);
  };

  Replay.prototype.setPlaying = function (on) {
    if (on && this.t >= this.t1) this.seek(this.t0);
    this.playing = on;
    this.lastFrame = null;
    $('play').textContent = on ? 'Pause' : 'Play';
  };

  Replay.prototype.select = function (i) {
    this.selected = i;
    this.robotRows.forEach((tr, k) => tr.classList.toggle('sel', k === i));
    this.dirty = true;
  };

  Replay.prototype.seek = function (t) {
    this.t = Math.min(this.t1, Math.max(this.t0, t));
    this.dirty = true;
  };

  Replay.prototype.resize = function () {
    const dpr = window.devicePixelRatio || 1;
    for (const id of ['arena', 'strip']) {
      const cv = $(id);
      const r = cv.getBoundingClientRect();
      cv.width = Math.max(1, Math.round(r.width * dpr));
      cv.height = Math.max(1, Math.round(r.height * dpr));
    }
    this.dpr = dpr;
    this.stripImage = null;
  };

  // the walls and start discs fill the canvas with a margin
  Replay.prototype.fit = function () {
    const cv = $('arena');
    const r = cv.getBoundingClientRect();
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    const add = (x, y, m) => {
      x0 = Math.min(x0, x - m);
      y0 = Math.min(y0, y - m);
      x1 = Math.max(x1, x + m);
      y1 = Math.max(y1, y + m);
    };
    for (const w of this.world.walls) for (const p of w.points) add(p[0], p[1], 0);
    for (const rb of this.world.robots) add(rb.start[0], rb.start[1], rb.radius_m);
    if (!(x0 < x1)) [x0, y0, x1, y1] = [-1, -1, 1, 1];
    // a margin for the mirror images beyond the walls
    const m = 0.08 * Math.max(x1 - x0, y1 - y0);
    [x0, y0, x1, y1] = [x0 - m, y0 - m, x1 + m, y1 + m];
    const pad = 20;
    const s = Math.min((r.width - 2 * pad) / (x1 - x0 || 1), (r.height - 2 * pad) / (y1 - y0 || 1));
    this.view = {
      s: Math.max(s, 1e-6),
      ox: (r.width - s * (x1 + x0)) / 2,
      oy: (r.height + s * (y1 + y0)) / 2,
    };
  };

  Replay.prototype.toPx = function (x, y) {
    const v = this.view;
    return [v.ox + v.s * x, v.oy - v.s * y];
  };

  Replay.prototype.discPx = function (i) {
    const s = this.view.s * this.world.robots[i].radius_m;
    return Math.max(4, s);
  };

  Replay.prototype.robotAt = function (px, py) {
    let best = -1;
    let bestD = Infinity;
    for (let i = 0; i < this.run.robots.length; i++) {
      const k = rowAt(this.run, i, this.t);
      if (k < 0) continue;
      const p = poseAt(this.run, k);
      const [x, y] = this.toPx(p.x, p.y);
      const d = Math.hypot(px - x, py - y);
      if (d <= this.discPx(i) + 6 && d < bestD) {
        best = i;
        bestD = d;
      }
    }
    return best;
  };

  Replay.prototype.frame = function (now) {
    if (this.playing) {
      if (this.lastFrame !== null) {
        const dt = now - this.lastFrame;
        this.frameTimes.push(dt);
        if (this.frameTimes.length > 600) this.frameTimes.shift();
        this.seek(this.t + dt * this.speed);
        if (this.t >= this.t1) this.setPlaying(false);
      }
      this.lastFrame = now;
    }
    if (this.dirty) {
      this.draw();
      this.dirty = false;
      this.framesDrawn++;
    }
  };

  Replay.prototype.draw = function () {
    const run = this.run;
    const cv = $('arena');
    const g = cv.getContext('2d');
    const dpr = this.dpr;
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = '#ffffff';
    g.fillRect(0, 0, cv.width, cv.height);
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.lineCap = 'round';
    g.lineJoin = 'round';
    // walls
    g.strokeStyle = '#000000';
    g.lineWidth = 2;
    for (const w of this.world.walls) {
      g.beginPath();
      w.points.forEach((p, k) => {
        const [x, y] = this.toPx(p[0], p[1]);
        if (k === 0) g.moveTo(x, y);
        else g.lineTo(x, y);
      });
      if (w.closed) g.closePath();
      g.stroke();
    }
    const rows = run.robots.map((_, i) => rowAt(run, i, this.t));
    // trails
    if (this.trail !== 'none') {
      run.robots.forEach((r, i) => this.drawTrail(g, r, rows[i]));
    }
    // the selected robot's detections, the steered one last and thick
    const sel = this.selected;
    const ks = rows[sel];
    const dets = detectionsAt(run, ks);
    if (ks >= 0 && dets.length) {
      const p = poseAt(run, ks);
      const [x0, y0] = this.toPx(p.x, p.y);
      const order = dets.filter((d) => !d.steered).concat(dets.filter((d) => d.steered));
      for (const d of order) {
        const a = p.theta + d.bearing;
        const [x1, y1] = this.toPx(p.x + d.range * Math.cos(a), p.y + d.range * Math.sin(a));
        g.strokeStyle = PROV_COLORS[d.provenance];
        g.lineWidth = d.steered ? 5 : 1.5;
        g.setLineDash(d.steered ? [] : [5, 3]);
        g.beginPath();
        g.moveTo(x0, y0);
        g.lineTo(x1, y1);
        g.stroke();
        g.setLineDash([]);
        g.fillStyle = PROV_COLORS[d.provenance];
        g.beginPath();
        g.arc(x1, y1, d.steered ? 5 : 3, 0, 2 * Math.PI);
        g.fill();
      }
    }
    // robots: disc in its colour, ring in its mode's colour, heading tick
    run.robots.forEach((r, i) => {
      const k = rows[i];
      if (k < 0) return;
      const p = poseAt(run, k);
      const [x, y] = this.toPx(p.x, p.y);
      const rad = this.discPx(i);
      const mode = run.meta.modes[run.c.mode[k]];
      g.fillStyle = rgb(r.color);
      g.beginPath();
      g.arc(x, y, rad, 0, 2 * Math.PI);
      g.fill();
      g.strokeStyle = modeColor(mode, run.c.mode[k]);
      g.lineWidth = Math.max(2, rad * 0.18);
      g.stroke();
      g.strokeStyle = '#111111';
      g.lineWidth = Math.max(1.5, rad * 0.15);
      g.beginPath();
      g.moveTo(x + 0.25 * rad * Math.cos(p.theta), y - 0.25 * rad * Math.sin(p.theta));
      g.lineTo(x + rad * Math.cos(p.theta), y - rad * Math.sin(p.theta));
      g.stroke();
      if (i === sel) {
        g.strokeStyle = '#000000';
        g.lineWidth = 1;
        g.setLineDash([3, 3]);
        g.beginPath();
        g.arc(x, y, rad + 5, 0, 2 * Math.PI);
        g.stroke();
        g.setLineDash([]);
      }
    });
    this.drawPanel(rows);
    this.drawStrip();
    const rel = this.t - this.t0;
    const slider = $('time');
    if (Number(slider.value) !== rel) slider.value = String(rel);
    $('clock').textContent = (this.t / 1000).toFixed(3) + ' s';
  };

  // the path up to now: all of it, or the last 10 s fading out; points closer
  // than a pixel to the last one drawn are skipped
  Replay.prototype.drawTrail = function (g, r, k) {
    if (k < 0) return;
    const run = this.run;
    const c = run.c;
    const tEnd = c.t[k];
    let a = r.row0;
    if (this.trail === 'fading') {
      a = lastAtOrBefore(c.t, r.row0, k + 1, tEnd - FADE_MS);
      if (a < r.row0) a = r.row0;
    }
    const s = run.meta.xy_step_m;
    const v = this.view;
    const pieces = this.trail === 'fading' ? 10 : 1;
    const span = Math.max(1, tEnd - c.t[a]);
    const bound = (p) =>
      p >= pieces ? k : Math.max(a, lastAtOrBefore(c.t, a, k + 1, c.t[a] + (span * p) / pieces));
    g.strokeStyle = rgb(r.color);
    g.lineWidth = 1.5;
    for (let p = 0; p < pieces; p++) {
      const ja = bound(p);
      const jb = bound(p + 1);
      if (jb <= ja) continue;
      g.globalAlpha = pieces === 1 ? 0.8 : 0.1 + (0.75 * (p + 1)) / pieces;
      g.beginPath();
      let lx = v.ox + v.s * c.x[ja] * s;
      let ly = v.oy - v.s * c.y[ja] * s;
      g.moveTo(lx, ly);
      for (let j = ja + 1; j <= jb; j++) {
        const x = v.ox + v.s * c.x[j] * s;
        const y = v.oy - v.s * c.y[j] * s;
        if (Math.abs(x - lx) + Math.abs(y - ly) >= 1 || j === jb) {
          g.lineTo(x, y);
          lx = x;
          ly = y;
        }
      }
      g.stroke();
    }
    g.globalAlpha = 1;
  };

  // the robot table's modes and the selected robot's IR bars
  Replay.prototype.drawPanel = function (rows) {
    const run = this.run;
    rows.forEach((k, i) => {
      const cell = this.modeCells[i];
      if (k < 0) {
        cell.textContent = '';
        return;
      }
      const m = run.c.mode[k];
      const name = run.meta.modes[m];
      if (cell.textContent !== name) {
        cell.textContent = name;
        cell.style.background = modeColor(name, m);
      }
    });
    const i = this.selected;
    const r = run.robots[i];
    $('ir-name').textContent = r.name;
    const ir = irAt(run, i, this.t);
    const cv = $('ir');
    const g = cv.getContext('2d');
    g.clearRect(0, 0, cv.width, cv.height);
    const thr = r.ir_threshold !== undefined && r.ir_threshold !== null ? r.ir_threshold : null;
    $('ir-note').textContent = !this.meta.has_ir
      ? 'no ir.csv in this run'
      : thr === null
        ? 'no avoidance threshold for a ' + r.controller + ' controller'
        : 'dashed line: avoidance threshold ' + thr + ' (red: above)';
    if (!ir) return;
    const max = this.world.ir.max_raw || 4095;
    const top = 10;
    const h = cv.height - 34;
    const yOf = (v) => top + h - h * Math.sqrt(Math.min(v, max) / max);
    const bw = (cv.width - 20) / 8;
    g.font = '10px system-ui, sans-serif';
    g.textAlign = 'center';
    for (let s = 0; s < 8; s++) {
      const v = ir[s];
      const f = Math.min(1, v / (thr || 150));
      g.fillStyle =
        thr !== null && v > thr ? '#d32f2f' : 'rgb(' + Math.round(160 + 90 * f) + ',' + Math.round(160 + 20 * f) + ',' + Math.round(160 - 130 * f) + ')';
      const x = 10 + s * bw;
      const y = yOf(v);
      g.fillRect(x + 2, y, bw - 4, top + h - y);
      g.fillStyle = '#222';
      g.fillText(String(v), x + bw / 2, top + h + 11);
      g.fillText('ps' + s, x + bw / 2, top + h + 22);
    }
    if (thr !== null) {
      const y = yOf(thr);
      g.strokeStyle = '#000';
      g.setLineDash([4, 3]);
      g.beginPath();
      g.moveTo(6, y);
      g.lineTo(cv.width - 6, y);
      g.stroke();
      g.setLineDash([]);
    }
  };

  // one row per robot coloured by mode over the whole run, and the time cursor
  Replay.prototype.drawStrip = function () {
    const cv = $('strip');
    const g = cv.getContext('2d');
    const W = cv.width;
    const H = cv.height;
    const n = this.run.robots.length;
    const span = Math.max(1, this.t1 - this.t0);
    if (!this.stripImage) {
      const off = document.createElement('canvas');
      off.width = W;
      off.height = H;
      const o = off.getContext('2d');
      o.fillStyle = '#f4f4f4';
      o.fillRect(0, 0, W, H);
      const rh = H / Math.max(1, n);
      this.modeRuns.forEach((runs, i) => {
        for (const m of runs) {
          const x0 = ((m.t0 - this.t0) / span) * W;
          const x1 = ((m.t1 - this.t0 + this.dtMs) / span) * W;
          o.fillStyle = modeColor(this.run.meta.modes[m.mode], m.mode);
          o.fillRect(Math.floor(x0), Math.floor(i * rh), Math.max(1, Math.ceil(x1 - x0)), Math.max(1, Math.ceil(rh) - 1));
        }
      });
      this.stripImage = off;
    }
    g.drawImage(this.stripImage, 0, 0);
    const x = ((this.t - this.t0) / span) * W;
    g.fillStyle = '#000';
    g.fillRect(Math.round(x) - 1, 0, 2 * (this.dpr || 1), H);
  };

  // the read-only test API
  Replay.prototype.exposeApi = function () {
    const self = this;
    const run = this.run;
    const readyMs = performance.now();
    const api = {
      version: this.meta.viewer_version,
      scenario: this.world.scenario,
      loadMs: readyMs,
      startMs: T0,
      robotCount: () => run.robots.length,
      robots: () => run.robots.map((r) => ({ name: r.name, color: r.color.slice(), radiusM: r.radius_m })),
      timeRange: () => [self.t0 / 1000, self.t1 / 1000],
      time: () => self.t / 1000,
      playing: () => self.playing,
      speed: () => self.speed,
      selected: () => self.selected,
      modes: () => run.meta.modes.slice(),
      pose: (i, t) => {
        const k = rowAt(run, i, Math.round(t * 1000));
        if (k < 0) return null;
        const p = poseAt(run, k);
        return { t: run.c.t[k] / 1000, x: p.x, y: p.y, theta: p.theta, mode: run.meta.modes[run.c.mode[k]] };
      },
      detections: (i, t) => detectionsAt(run, rowAt(run, i, Math.round(t * 1000))),
      ir: (i, t) => irAt(run, i, Math.round(t * 1000)),
      metricsShown: () => {
        const out = {};
        for (const td of document.querySelectorAll('#metrics td[data-key]')) {
          out[td.dataset.key] = td.dataset.value !== undefined ? Number(td.dataset.value) : td.textContent;
        }
        return out;
      },
      // page (CSS px, viewport) coordinates of a world point
      worldToPage: (x, y) => {
        const r = $('arena').getBoundingClientRect();
        const [px, py] = self.toPx(x, y);
        return [r.left + px, r.top + py];
      },
      discPx: (i) => self.discPx(i),
      provenanceColors: () => Object.assign({}, PROV_COLORS),
      // quantisation of the packed data: positions (m), headings, bearings (rad), ranges (m)
      resolution: () => ({
        xyM: run.meta.xy_step_m,
        thetaRad: (2 * Math.PI) / 65536,
        bearingRad: (2 * Math.PI) / run.meta.bearing_steps,
        rangeM: run.meta.range_step_m,
      }),
      framesDrawn: () => self.framesDrawn,
      frameStats: () => {
        const f = self.frameTimes.slice().sort((a, b) => a - b);
        if (!f.length) return { frames: 0 };
        const mean = f.reduce((a, b) => a + b, 0) / f.length;
        return { frames: f.length, meanMs: mean, p95Ms: f[Math.floor(f.length * 0.95)], maxMs: f[f.length - 1] };
      },
    };
    window.wallfollowReplay = Object.freeze(api);
  };

  start().catch(fail);
})();
