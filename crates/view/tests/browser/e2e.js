// End-to-end test of the replay page in a real headless Chromium (issue #13,
// item 6), driven by playwright-core (ci/browser-test.sh installs both).
//
//   node crates/view/tests/browser/e2e.js RUN_DIR...      (each with replay.html)
//
// Per run: the page loads from file:// with the network off and no console
// errors; the test API's robot count, time range, shown metrics and poses at
// three times equal the run's own files; the UI seeks (slider) to a time where
// a robot steered on a wall reflection (from detections.csv) and selects that
// robot by clicking it; a screenshot shows each robot's colour where
// trajectory.csv puts it and the reflected ray's colour along that detection;
// playback (space) advances the clock. Env: CHROMIUM (default
// /usr/bin/chromium), WALLFOLLOW_BLESS=1 writes the first run's screenshot to
// docs/img/viewer.png, WALLFOLLOW_SHOTS=DIR keeps every screenshot.
'use strict';

const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const zlib = require('node:zlib');
const { chromium } = require('playwright-core');

const FLAGS = [
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
  '--disable-gpu',
];

// RFC 4180 CSV (quoted fields with "" escapes) into rows of strings
function parseCsv(text) {
  const rows = [];
  let row = [];
  let f = '';
  let q = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (q) {
      if (c === '"' && text[i + 1] === '"') {
        f += '"';
        i++;
      } else if (c === '"') q = false;
      else f += c;
    } else if (c === '"') q = true;
    else if (c === ',') {
      row.push(f);
      f = '';
    } else if (c === '\n') {
      row.push(f);
      rows.push(row);
      row = [];
      f = '';
    } else if (c !== '\r') f += c;
  }
  if (f !== '' || row.length) {
    row.push(f);
    rows.push(row);
  }
  const head = rows.shift();
  return rows.map((r) => Object.fromEntries(head.map((h, k) => [h, r[k]])));
}

// PNG (8-bit RGB or RGBA, not interlaced: what Chromium's screenshots are) to pixels
function decodePng(buf) {
  if (buf.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
  let o = 8;
  let w = 0;
  let h = 0;
  let ch = 0;
  const idat = [];
  while (o < buf.length) {
    const len = buf.readUInt32BE(o);
    const type = buf.toString('latin1', o + 4, o + 8);
    const data = buf.subarray(o + 8, o + 8 + len);
    if (type === 'IHDR') {
      w = data.readUInt32BE(0);
      h = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error('PNG: only 8-bit, non-interlaced');
      ch = { 2: 3, 6: 4 }[data[9]];
      if (!ch) throw new Error('PNG: colour type ' + data[9]);
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    o += 12 + len;
  }
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = w * ch;
  const px = Buffer.alloc(h * stride);
  for (let y = 0; y < h; y++) {
    const ft = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= ch ? px[y * stride + x - ch] : 0;
      const b = y > 0 ? px[(y - 1) * stride + x] : 0;
      const c = x >= ch && y > 0 ? px[(y - 1) * stride + x - ch] : 0;
      let v = src[x];
      if (ft === 1) v += a;
      else if (ft === 2) v += b;
      else if (ft === 3) v += (a + b) >> 1;
      else if (ft === 4) {
        const p = a + b - c;
        const pa = Math.abs(p - a);
        const pb = Math.abs(p - b);
        const pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      px[y * stride + x] = v & 255;
    }
  }
  return {
    w,
    h,
    at: (x, y) => {
      const i = Math.round(y) * stride + Math.round(x) * ch;
      return [px[i], px[i + 1], px[i + 2]];
    },
  };
}

const near = (a, b, tol) => Math.max(Math.abs(a[0] - b[0]), Math.abs(a[1] - b[1]), Math.abs(a[2] - b[2])) <= tol;
const wrap = (a) => Math.atan2(Math.sin(a), Math.cos(a));

let failures = 0;
function check(ok, what) {
  if (!ok) {
    failures++;
    console.log('FAIL ' + what);
  }
  return ok;
}

// every number of summary.json, by dotted key
function leaves(o, p, out) {
  for (const [k, v] of Object.entries(o)) {
    if (v !== null && typeof v === 'object' && !Array.isArray(v)) leaves(v, p + k + '.', out);
    else if (typeof v === 'number') out[p + k] = v;
  }
  return out;
}

async function testRun(ctx, dir, shotPath) {
  const name = path.basename(dir);
  const traj = parseCsv(fs.readFileSync(path.join(dir, 'trajectory.csv'), 'utf8'));
  const dets = parseCsv(fs.readFileSync(path.join(dir, 'detections.csv'), 'utf8'));
  const summary = JSON.parse(fs.readFileSync(path.join(dir, 'summary.json'), 'utf8'));
  const world = JSON.parse(fs.readFileSync(path.join(dir, 'world.json'), 'utf8'));
  const page = await ctx.newPage();
  const errors = [];
  const requests = [];
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => {
    if (!/^(file|data|blob):/.test(r.url())) requests.push(r.url());
  });
  const url = 'file://' + path.resolve(dir, 'replay.html');
  await page.goto(url);
  await page.waitForFunction(() => window.wallfollowReplay || window.wallfollowReplayError, null, { timeout: 20000 });
  const broken = await page.evaluate(() => window.wallfollowReplayError || null);
  if (!check(!broken, name + ': the page reports ' + broken)) return;
  const api = (f, ...a) => page.evaluate(([f, a]) => window.wallfollowReplay[f](...a), [f, a]);
  const loadMs = await page.evaluate(() => window.wallfollowReplay.loadMs);
  console.log(name + ': loaded in ' + loadMs.toFixed(0) + ' ms (performance.now at ready)');

  // robots, time range, metrics
  const names = world.robots.map((r) => r.name);
  const inTraj = Array.from(new Set(traj.map((r) => r.robot)));
  check((await api('robotCount')) === inTraj.length && inTraj.length === names.length, name + ': robot count');
  let t0 = Infinity;
  let t1 = -Infinity;
  for (const r of traj) {
    t0 = Math.min(t0, Number(r.t));
    t1 = Math.max(t1, Number(r.t));
  }
  const range = await api('timeRange');
  check(Math.abs(range[0] - t0) < 1e-9 && Math.abs(range[1] - t1) < 1e-9, name + ': time range ' + range + ' vs ' + [t0, t1]);
  const want = leaves(summary, '', {});
  const shown = await api('metricsShown');
  let nMetrics = 0;
  for (const [k, v] of Object.entries(want)) {
    nMetrics++;
    check(shown[k] === v, name + ': metric ' + k + ' shown as ' + shown[k] + ', summary.json ' + v);
  }
  check(nMetrics > 5, name + ': metrics in summary.json');
  const visible = await page.$$eval('#metrics td[data-key]', (tds) => tds.filter((t) => t.offsetParent !== null && t.textContent.trim()).length);
  check(visible >= nMetrics, name + ': metrics visible in the panel (' + visible + ')');

  // poses at three times, every robot, against trajectory.csv
  const rowsBy = {};
  for (const r of traj) (rowsBy[r.robot] = rowsBy[r.robot] || []).push(r);
  for (const f of [0.2, 0.55, 0.9]) {
    const t = Number(rowsBy[names[0]][Math.floor(f * (rowsBy[names[0]].length - 1))].t);
    for (let i = 0; i < names.length; i++) {
      const row = rowsBy[names[i]].filter((r) => Number(r.t) <= t + 1e-9).pop();
      const p = await api('pose', i, t);
      const ok =
        Math.abs(p.x - Number(row.x)) <= 2e-5 &&
        Math.abs(p.y - Number(row.y)) <= 2e-5 &&
        Math.abs(wrap(p.theta - Number(row.theta))) <= 2e-4 &&
        p.mode === row.mode;
      check(ok, name + ': pose of ' + names[i] + ' at ' + t + ' s: ' + JSON.stringify(p) + ' vs ' + JSON.stringify(row));
    }
  }

  // a steered wall reflection, from detections.csv
  // a follower's (controller track), as the paper's mirror image
  const followers = new Set(world.robots.filter((r) => r.controller === 'track').map((r) => r.name));
  const refl = dets.filter((d) => d.steered === '1' && d.provenance === 'wall' && followers.has(d.robot));
  if (!check(refl.length > 0, name + ': detections.csv has a follower steering on a wall reflection')) return;
  const d = refl[Math.floor(refl.length / 2)];
  const ri = names.indexOf(d.robot);
  const tMs = Math.round(Number(d.t) * 1000);
  // seek with the slider, as a user does
  await page.$eval(
    '#time',
    (el, v) => {
      el.value = String(v);
      el.dispatchEvent(new Event('input', { bubbles: true }));
    },
    tMs - Math.round(t0 * 1000),
  );
  check(Math.abs((await api('time')) - tMs / 1000) < 1e-9, name + ': slider seek to ' + d.t);
  // select the receiver by clicking it
  const pr = await api('pose', ri, tMs / 1000);
  const [cx, cy] = await api('worldToPage', pr.x, pr.y);
  await page.mouse.click(cx, cy);
  check((await api('selected')) === ri, name + ': click selects ' + d.robot);
  const shownDets = await api('detections', ri, tMs / 1000);
  const st = shownDets.filter((x) => x.steered);
  const res = await api('resolution');
  check(
    st.length === 1 &&
      st[0].provenance === 'wall' &&
      Math.abs(wrap(st[0].bearing - Number(d.bearing_rad))) <= res.bearingRad / 2 + 1e-6 &&
      Math.abs(st[0].range - Number(d.range_m)) <= res.rangeM / 2 + 1e-6,
    name + ': the steered detection at ' + d.t + ': ' + JSON.stringify(st) + ' vs ' + JSON.stringify(d),
  );
  const allAt = dets.filter((x) => x.robot === d.robot && x.t === d.t);
  check(shownDets.length === allAt.length, name + ': ' + shownDets.length + ' detections at ' + d.t + ', csv ' + allAt.length);
  await page.waitForTimeout(150);
  const png = await page.screenshot();
  if (shotPath) fs.writeFileSync(shotPath, png);
  const img = decodePng(png);
  // each robot's colour inside its disc, behind its heading tick, where trajectory.csv puts it
  for (let i = 0; i < names.length; i++) {
    const row = rowsBy[names[i]].filter((r) => Math.round(Number(r.t) * 1000) <= tMs).pop();
    const p = { x: Number(row.x), y: Number(row.y), theta: Number(row.theta) };
    const [x, y] = await api('worldToPage', p.x, p.y);
    const r = await api('discPx', i);
    const bx = x - 0.5 * r * Math.cos(p.theta);
    const by = y + 0.5 * r * Math.sin(p.theta);
    const c = world.robots[i].color;
    let hits = 0;
    for (const [dx, dy] of [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]) if (near(img.at(bx + dx, by + dy), c, 40)) hits++;
    check(hits >= 3, name + ': colour of ' + names[i] + ' at (' + bx.toFixed(0) + ',' + by.toFixed(0) + '): ' + img.at(bx, by) + ' vs ' + c);
  }
  // the reflected ray's colour along the steered detection, outside the disc
  const colors = await api('provenanceColors');
  const magenta = [1, 3, 5].map((k) => parseInt(colors.wall.slice(k, k + 2), 16));
  const a = pr.theta + Number(d.bearing_rad);
  const [ex, ey] = await api('worldToPage', pr.x + Number(d.range_m) * Math.cos(a), pr.y + Number(d.range_m) * Math.sin(a));
  const rr = await api('discPx', ri);
  const len = Math.hypot(ex - cx, ey - cy);
  const box = await page.$eval('#arena', (el) => {
    const r = el.getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom];
  });
  let onRay = 0;
  let samples = 0;
  // the part of the ray on the arena's canvas (a mirror image may lie beyond it)
  for (let s = rr + 3; s < len - 6; s += 2) {
    const x = cx + ((ex - cx) * s) / len;
    const y = cy + ((ey - cy) * s) / len;
    if (x < box[0] + 2 || y < box[1] + 2 || x > box[2] - 2 || y > box[3] - 2) continue;
    samples++;
    if (near(img.at(x, y), magenta, 60)) onRay++;
  }
  check(samples > 3 && onRay >= 0.6 * samples, name + ': reflected-ray colour on ' + onRay + ' of ' + samples + ' points of the ray');

  // playback advances the clock (space), at the chosen speed
  await page.selectOption('#speed', '4');
  const before = await api('time');
  await page.keyboard.press('Space');
  await page.waitForTimeout(1000);
  const playing = await api('playing');
  const after = await api('time');
  await page.keyboard.press('Space');
  check(playing && after > before + 1.5, name + ': playback at 4x moved the clock from ' + before + ' to ' + after);
  check(!(await api('playing')), name + ': space pauses');
  const stats = await api('frameStats');
  console.log(name + ': ' + stats.frames + ' frames while playing, mean ' + (stats.meanMs || 0).toFixed(1) + ' ms, p95 ' + (stats.p95Ms || 0).toFixed(1) + ' ms');
  check(errors.length === 0, name + ': console errors: ' + errors.join(' | '));
  check(requests.length === 0, name + ': network requests: ' + requests.join(' '));
  await page.close();
}

async function main() {
  const dirs = process.argv.slice(2);
  if (!dirs.length) throw new Error('usage: e2e.js RUN_DIR...');
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'wallfollow-chromium-'));
  const ctx = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: FLAGS,
    offline: true,
    viewport: { width: 1280, height: 800 },
    deviceScaleFactor: 1,
  });
  try {
    const shots = process.env.WALLFOLLOW_SHOTS;
    for (const [k, dir] of dirs.entries()) {
      let shot = shots ? path.join(shots, path.basename(dir) + '.png') : null;
      if (k === 0 && process.env.WALLFOLLOW_BLESS === '1') shot = path.join(__dirname, '../../../../docs/img/viewer.png');
      if (shot) fs.mkdirSync(path.dirname(shot), { recursive: true });
      await testRun(ctx, dir, shot);
    }
  } finally {
    await ctx.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
  if (failures) {
    console.log(failures + ' check(s) failed');
    process.exit(1);
  }
  console.log('browser test: all checks passed');
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
