// wallfollow replay: decoding the packed data and looking things up in it.
// Pure functions, no DOM: the page uses them, and node --test checks them
// (web/test/decode.test.js). The packing is crates/view/src/pack.rs.
'use strict';

const WF_B64 = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/';

/** Standard base64 (RFC 4648, padded; whitespace ignored) to bytes, in plain JavaScript. */
function base64ToBytesPortable(text) {
  const table = new Int16Array(256).fill(-1);
  for (let i = 0; i < 64; i++) table[WF_B64.charCodeAt(i)] = i;
  let clean = /\s/.test(text) ? text.replace(/\s+/g, '') : text;
  let end = clean.length;
  let pad = 0;
  while (end > 0 && clean.charCodeAt(end - 1) === 61) {
    end--;
    pad++;
  }
  if (pad > 2 || end % 4 === 1) throw new Error('base64: bad length');
  const out = new Uint8Array(Math.floor((end * 3) / 4));
  let o = 0;
  let i = 0;
  const val = (k) => {
    const v = table[clean.charCodeAt(k) & 255];
    if (v < 0 || clean.charCodeAt(k) > 255) throw new Error('base64: bad character at ' + k);
    return v;
  };
  for (; i + 4 <= end; i += 4) {
    const n = (val(i) << 18) | (val(i + 1) << 12) | (val(i + 2) << 6) | val(i + 3);
    out[o++] = n >> 16;
    out[o++] = (n >> 8) & 255;
    out[o++] = n & 255;
  }
  const rest = end - i;
  if (rest >= 2) {
    const n = (val(i) << 18) | (val(i + 1) << 12) | (rest === 3 ? val(i + 2) << 6 : 0);
    out[o++] = n >> 16;
    if (rest === 3) out[o++] = (n >> 8) & 255;
  }
  return out.subarray(0, o);
}

/**
 * Base64 to bytes: the platform's atob where there is one (fast), else
 * base64ToBytesPortable. Both refuse what is not base64.
 */
function base64ToBytes(text) {
  if (typeof atob !== 'function') return base64ToBytesPortable(text);
  let bin;
  try {
    bin = atob(text);
  } catch (e) {
    return base64ToBytesPortable(text); // throws with the position
  }
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

const WF_TYPES = {
  u8: [1, Uint8Array],
  u16: [2, Uint16Array],
  i32: [4, Int32Array],
  u32: [4, Uint32Array],
};

/**
 * One column of the decompressed blob as a typed array: the byte planes put
 * back together (little-endian), then, for a delta column, the running sum
 * (wrapping in the element type).
 */
function decodeColumn(bytes, col) {
  const spec = WF_TYPES[col.type];
  if (!spec) throw new Error('column ' + col.name + ': unknown type ' + col.type);
  const [w, Ctor] = spec;
  const n = col.len;
  if (col.offset + n * w > bytes.length) throw new Error('column ' + col.name + ': past the end of the data');
  const le = new Uint8Array(n * w);
  if (w === 1) le.set(bytes.subarray(col.offset, col.offset + n));
  else {
    for (let p = 0; p < w; p++) {
      const base = col.offset + p * n;
      for (let i = 0; i < n; i++) le[i * w + p] = bytes[base + i];
    }
  }
  const v = new Ctor(le.buffer);
  if (col.delta) {
    for (let i = 1; i < n; i++) v[i] = v[i - 1] + v[i];
  }
  return v;
}

/** Every column of the blob, by name. */
function decodeColumns(bytes, columns) {
  const out = {};
  for (const c of columns) out[c.name] = decodeColumn(bytes, c);
  return out;
}

/**
 * The index of the last element of the sorted `arr[lo..hi)` that is <= `x`,
 * or lo - 1 if there is none (binary search).
 */
function lastAtOrBefore(arr, lo, hi, x) {
  let a = lo;
  let b = hi;
  while (a < b) {
    const m = (a + b) >>> 1;
    if (arr[m] <= x) a = m + 1;
    else b = m;
  }
  return a - 1;
}

/** Prefix sums: `out[i]` = sum of `counts[0..i)`, length counts.length + 1. */
function prefixSums(counts) {
  const out = new Uint32Array(counts.length + 1);
  for (let i = 0; i < counts.length; i++) out[i + 1] = out[i] + counts[i];
  return out;
}

/** An angle of `steps` per turn as radians in (-pi, pi]. */
function stepsToRad(v, steps) {
  let a = (v / steps) * 2 * Math.PI;
  if (a > Math.PI) a -= 2 * Math.PI;
  return a;
}

/**
 * Bearings from their packed form (crates/view/src/replay.rs,
 * `predict_bearings`): each value is the zigzag-coded difference, modulo
 * `steps`, from the last bearing with the same key and the same rank among its
 * row's detections of that key (0 for the first).
 */
function unpredictBearings(key, zz, dcount, steps) {
  const out = new Uint16Array(zz.length);
  let maxKey = 0;
  for (let j = 0; j < key.length; j++) if (key[j] > maxKey) maxKey = key[j];
  let maxCount = 0;
  for (let r = 0; r < dcount.length; r++) if (dcount[r] > maxCount) maxCount = dcount[r];
  // last bearing per (key, rank), and each key's count so far in the row
  const last = new Uint16Array((maxKey + 1) * Math.max(1, maxCount));
  const rank = new Uint16Array(maxKey + 1);
  let j = 0;
  for (let r = 0; r < dcount.length; r++) {
    const a = j;
    for (let c = 0; c < dcount[r]; c++, j++) {
      const k = key[j];
      const slot = k * maxCount + rank[k]++;
      const z = zz[j];
      const d = z & 1 ? -((z + 1) >> 1) : z >> 1;
      const q = (((last[slot] + d) % steps) + steps) % steps;
      last[slot] = q;
      out[j] = q;
    }
    for (let i = a; i < j; i++) rank[key[i]] = 0;
  }
  return out;
}

/**
 * The run decoded: per robot, views of its rows. `meta` is the page's JSON,
 * `bytes` the decompressed blob.
 */
function buildRun(meta, bytes) {
  const c = decodeColumns(bytes, meta.columns);
  c.det_bearing = unpredictBearings(c.det_key, c.det_bearing, c.dcount, meta.bearing_steps);
  const detStart = prefixSums(c.dcount);
  const irRows = c.ir_t.length;
  const robots = meta.world.robots.map((r, i) => {
    const rows = meta.robots[i];
    return Object.assign({}, r, rows, { index: i });
  });
  return { meta, c, detStart, irRows, robots };
}

/** Trajectory row of robot `i` at time `tMs` (the last at or before; its first before it). */
function rowAt(run, i, tMs) {
  const r = run.robots[i];
  if (r.rows === 0) return -1;
  const k = lastAtOrBefore(run.c.t, r.row0, r.row0 + r.rows, tMs);
  return k < r.row0 ? r.row0 : k;
}

/** Pose of robot `i` at trajectory row `k`: x, y (m), theta (rad, (-pi, pi]). */
function poseAt(run, k) {
  const s = run.meta.xy_step_m;
  return {
    x: run.c.x[k] * s,
    y: run.c.y[k] * s,
    theta: stepsToRad(run.c.theta[k], 65536),
  };
}

const WF_PROVENANCE = ['direct', 'wall', 'corner', 'body', 'unknown'];

/**
 * The detections of trajectory row `k`, decoded: sender (robot index, null if
 * unknown), provenance, whether the controller steered on it, bearing (rad,
 * robot frame) and range (m).
 */
function detectionsAt(run, k) {
  const out = [];
  if (k < 0) return out;
  const m = run.meta;
  const n = m.world.robots.length;
  const steer = run.c.steer[k];
  const a = run.detStart[k];
  for (let j = a; j < run.detStart[k + 1]; j++) {
    const key = run.c.det_key[j];
    const s = Math.floor(key / 5);
    out.push({
      sender: s < n ? s : null,
      provenance: WF_PROVENANCE[key % 5],
      steered: j - a === steer,
      bearing: stepsToRad(run.c.det_bearing[j], m.bearing_steps),
      range: run.c.det_range[j] * m.range_step_m,
    });
  }
  return out;
}

/** The eight IR values of robot `i` at time `tMs` (the last row at or before), or null. */
function irAt(run, i, tMs) {
  const r = run.robots[i];
  if (r.ir_rows === 0) return null;
  const k = lastAtOrBefore(run.c.ir_t, r.ir0, r.ir0 + r.ir_rows, tMs);
  if (k < r.ir0) return null;
  const v = [];
  for (let s = 0; s < 8; s++) v.push(run.c.ir[s * run.irRows + k]);
  return v;
}

/** [first, last] time of any robot's rows, ms. */
function timeRangeMs(run) {
  let a = Infinity;
  let b = -Infinity;
  for (const r of run.robots) {
    if (r.rows === 0) continue;
    a = Math.min(a, run.c.t[r.row0]);
    b = Math.max(b, run.c.t[r.row0 + r.rows - 1]);
  }
  return a <= b ? [a, b] : [0, 0];
}

/**
 * Mode runs of robot `i`: [{mode, t0, t1}] (ms) where the mode stays the same,
 * for the timeline strip.
 */
function modeRuns(run, i) {
  const r = run.robots[i];
  const out = [];
  for (let k = r.row0; k < r.row0 + r.rows; k++) {
    const m = run.c.mode[k];
    const t = run.c.t[k];
    const last = out[out.length - 1];
    if (last && last.mode === m) last.t1 = t;
    else out.push({ mode: m, t0: t, t1: t });
  }
  return out;
}

if (typeof module !== 'undefined') {
  module.exports = {
    base64ToBytes,
    base64ToBytesPortable,
    decodeColumn,
    decodeColumns,
    lastAtOrBefore,
    prefixSums,
    stepsToRad,
    unpredictBearings,
    buildRun,
    rowAt,
    poseAt,
    detectionsAt,
    irAt,
    timeRangeMs,
    modeRuns,
  };
}
