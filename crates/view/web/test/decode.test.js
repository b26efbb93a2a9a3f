// node --test crates/view/web/test/: the page's decoding and lookups.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const zlib = require('node:zlib');
const d = require('../decode.js');

test('base64 decodes the RFC 4648 vectors and refuses bad text', () => {
  for (const f of [d.base64ToBytes, d.base64ToBytesPortable]) base64Cases(f);
});

function base64Cases(dec) {
  const d = { base64ToBytes: dec };
  const cases = { '': '', Zg: 'f', 'Zg==': 'f', 'Zm8=': 'fo', Zm9v: 'foo', 'Zm9vYg==': 'foob', 'Zm9vYmE=': 'fooba', Zm9vYmFy: 'foobar' };
  for (const [enc, plain] of Object.entries(cases)) {
    assert.equal(Buffer.from(d.base64ToBytes(enc)).toString('latin1'), plain, enc);
  }
  assert.deepEqual(Array.from(d.base64ToBytes('//4A')), [0xff, 0xfe, 0x00]);
  assert.deepEqual(Array.from(d.base64ToBytes('Zm9v\nYmFy ')), Array.from(Buffer.from('foobar')));
  const bytes = new Uint8Array(1000).map((_, i) => (i * 37 + 11) & 255);
  assert.deepEqual(d.base64ToBytes(Buffer.from(bytes).toString('base64')), bytes);
  assert.throws(() => d.base64ToBytes('Zm9v!a=='), /bad character at 4/);
  assert.throws(() => d.base64ToBytes('Z'), /bad length/);
}

// the packing of crates/view/src/pack.rs, redone here: planes of little-endian bytes
function shuffle(le, w) {
  const n = le.length / w;
  const out = new Uint8Array(le.length);
  for (let p = 0; p < w; p++) for (let i = 0; i < n; i++) out[p * n + i] = le[i * w + p];
  return out;
}

test('columns: byte planes put back, deltas summed with wrapping', () => {
  // the bytes pack.rs's unit test writes for u8 [1,2], u16 [0x0102,0x0304], i32 delta [5,3]
  const blob = new Uint8Array([1, 2, 0x02, 0x04, 0x01, 0x03, 5, 0xfe, 0, 0xff, 0, 0xff, 0, 0xff]);
  const cols = d.decodeColumns(blob, [
    { name: 'a', type: 'u8', len: 2, offset: 0, delta: false },
    { name: 'b', type: 'u16', len: 2, offset: 2, delta: false },
    { name: 'c', type: 'i32', len: 2, offset: 6, delta: true },
  ]);
  assert.deepEqual(Array.from(cols.a), [1, 2]);
  assert.deepEqual(Array.from(cols.b), [0x0102, 0x0304]);
  assert.deepEqual(Array.from(cols.c), [5, 3]);
  // u16 angles wrap: 65000 -> 100 is +636
  const th = Uint16Array.from([65000, (100 - 65000) & 0xffff]);
  const got = d.decodeColumn(shuffle(new Uint8Array(th.buffer), 2), { name: 't', type: 'u16', len: 2, offset: 0, delta: true });
  assert.deepEqual(Array.from(got), [65000, 100]);
  assert.throws(() => d.decodeColumn(blob, { name: 'z', type: 'u32', len: 9, offset: 0 }), /past the end/);
  assert.throws(() => d.decodeColumn(blob, { name: 'z', type: 'f64', len: 1, offset: 0 }), /unknown type/);
});

test('binary search finds the last element at or before a value within bounds', () => {
  const a = Int32Array.from([0, 32, 64, 96, 0, 32, 64]);
  assert.equal(d.lastAtOrBefore(a, 0, 4, -1), -1);
  assert.equal(d.lastAtOrBefore(a, 0, 4, 0), 0);
  assert.equal(d.lastAtOrBefore(a, 0, 4, 63), 1);
  assert.equal(d.lastAtOrBefore(a, 0, 4, 64), 2);
  assert.equal(d.lastAtOrBefore(a, 0, 4, 1e9), 3);
  // the second robot's rows 4..7 only
  assert.equal(d.lastAtOrBefore(a, 4, 7, 40), 5);
  assert.equal(d.lastAtOrBefore(a, 4, 7, -5), 3);
  // equal times: the last of them
  assert.equal(d.lastAtOrBefore(Int32Array.from([1, 2, 2, 2, 3]), 0, 5, 2), 3);
  assert.deepEqual(Array.from(d.prefixSums([2, 0, 3])), [0, 2, 2, 5]);
});

test('bearings come back from their differences to the last of the same key and rank', () => {
  // rows of 3, 2 and 2 detections; keys 7, 7, 9 | 7, 9 | 9, 7
  const key = [7, 7, 9, 7, 9, 9, 7];
  const q = [10, 4090, 100, 12, 98, 97, 4095];
  // the prediction: (7,0) then (7,1), (9,0) | (7,0) <- 10, (9,0) <- 100 | (9,0) <- 98, (7,0) <- 12
  const pred = [0, 0, 0, 10, 100, 98, 12];
  const zz = q.map((v, i) => {
    let d = (((v - pred[i]) % 4096) + 4096) % 4096;
    if (d >= 2048) d -= 4096;
    return d >= 0 ? 2 * d : -2 * d - 1;
  });
  // the same vectors as replay.rs's unit test of predict_bearings
  assert.deepEqual(zz, [20, 11, 200, 4, 3, 1, 25]);
  assert.deepEqual(Array.from(d.unpredictBearings(key, zz, [3, 2, 2], 4096)), q);
});

test('angles of n steps per turn come back in (-pi, pi]', () => {
  assert.equal(d.stepsToRad(0, 65536), 0);
  assert.ok(Math.abs(d.stepsToRad(32768, 65536) - Math.PI) < 1e-12);
  assert.ok(Math.abs(d.stepsToRad(49152, 65536) + Math.PI / 2) < 1e-12);
  assert.ok(Math.abs(d.stepsToRad(1024, 4096) - Math.PI / 2) < 1e-12);
});

// a two-robot run packed as pack.rs packs one, through zlib as in the page
function packRun() {
  const parts = [];
  const columns = [];
  let offset = 0;
  const add = (name, Ctor, values, delta) => {
    const v = Ctor.from(values);
    if (delta) for (let i = v.length - 1; i > 0; i--) v[i] = v[i] - v[i - 1];
    const w = v.BYTES_PER_ELEMENT;
    const sh = shuffle(new Uint8Array(v.buffer), w);
    parts.push(sh);
    columns.push({ name, type: { 1: 'u8', 2: 'u16', 4: Ctor === Int32Array ? 'i32' : 'u32' }[w], len: v.length, offset, delta });
    offset += sh.length;
  };
  // robot 0: rows at 32, 64, 96 ms; robot 1: 32, 64
  add('t', Int32Array, [32, 64, 96, 32, 64], true);
  add('x', Int32Array, [100000, 100250, 100500, -5, -10], true);
  add('y', Int32Array, [0, 0, 1, 20000, 20000], true);
  add('theta', Uint16Array, [65500, 10, 40, 16384, 16384], true);
  add('mode', Uint8Array, [0, 0, 1, 2, 2], false);
  add('dcount', Uint8Array, [0, 0, 0, 2, 1], false);
  // row 3 steers on its second detection, the others on none (255)
  add('steer', Uint8Array, [255, 255, 255, 1, 255], false);
  // sender * 5 + provenance: (0, direct), (0, wall), (2 = unknown, unknown)
  add('det_key', Uint8Array, [0, 1, 14], false);
  // zigzag differences from the prediction (0 for a key's first): 0, +1024, -1024
  add('det_bearing', Uint16Array, [0, 2048, 2047], false);
  add('det_range', Uint16Array, [250, 400, 1000], false);
  add('ir_t', Int32Array, [32, 64, 32], true);
  // sensor-major: ir0 of rows 0..2, then ir1, ...
  const ir = [];
  for (let s = 0; s < 8; s++) ir.push(10 + s, 20 + s, 30 + s);
  add('ir', Uint16Array, ir, false);
  const blob = new Uint8Array(offset);
  let o = 0;
  for (const p of parts) {
    blob.set(p, o);
    o += p.length;
  }
  const meta = {
    world: { robots: [{ name: 'a', color: [1, 2, 3] }, { name: 'b', color: [4, 5, 6] }] },
    modes: ['wall_follow', 'avoiding', 'tracking'],
    xy_step_m: 1e-5,
    bearing_steps: 4096,
    range_step_m: 1e-3,
    robots: [
      { row0: 0, rows: 3, det0: 0, dets: 0, ir0: 0, ir_rows: 2 },
      { row0: 3, rows: 2, det0: 0, dets: 3, ir0: 2, ir_rows: 1 },
    ],
    columns,
  };
  const b64 = zlib.deflateSync(blob).toString('base64');
  return { meta, b64 };
}

test('a packed run decodes: poses, detections, IR and modes by time', async () => {
  const { meta, b64 } = packRun();
  // the page's path: base64, then DecompressionStream('deflate')
  const packed = d.base64ToBytes(b64);
  const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream('deflate'));
  const bytes = new Uint8Array(await new Response(stream).arrayBuffer());
  const run = d.buildRun(meta, bytes);
  assert.deepEqual(d.timeRangeMs(run), [32, 96]);
  // before the first row: the first row; between rows: the last before
  assert.equal(d.rowAt(run, 0, 0), 0);
  assert.equal(d.rowAt(run, 0, 70), 1);
  assert.equal(d.rowAt(run, 1, 1000), 4);
  const p = d.poseAt(run, d.rowAt(run, 0, 96));
  assert.ok(Math.abs(p.x - 1.005) < 1e-12 && Math.abs(p.y - 1e-5) < 1e-12, JSON.stringify(p));
  assert.ok(Math.abs(p.theta - (40 / 65536) * 2 * Math.PI) < 1e-12);
  const q = d.poseAt(run, 0);
  assert.ok(q.theta < 0 && q.theta > -0.01, 'a heading just below 2 pi reads as just below 0');
  assert.ok(Math.abs(d.poseAt(run, 4).x + 1e-4) < 1e-12);
  // detections: robot 1's first row has two, its second one
  const dets = d.detectionsAt(run, d.rowAt(run, 1, 32));
  assert.equal(dets.length, 2);
  assert.deepEqual(
    dets.map((x) => [x.sender, x.provenance, x.steered]),
    [[0, 'direct', false], [0, 'wall', true]],
  );
  assert.ok(Math.abs(dets[1].bearing - Math.PI / 2) < 1e-12 && Math.abs(dets[1].range - 0.4) < 1e-12);
  const late = d.detectionsAt(run, 4);
  assert.deepEqual([late[0].sender, late[0].provenance], [null, 'unknown'], 'sender 2 of 2 robots is unknown');
  assert.ok(Math.abs(late[0].bearing + Math.PI / 2) < 1e-12);
  assert.deepEqual(d.detectionsAt(run, 0), []);
  assert.deepEqual(d.detectionsAt(run, -1), []);
  // IR: robot 0 has rows at 32 and 64 ms, robot 1 one at 32
  assert.deepEqual(d.irAt(run, 0, 40), [10, 11, 12, 13, 14, 15, 16, 17]);
  assert.deepEqual(d.irAt(run, 0, 64), [20, 21, 22, 23, 24, 25, 26, 27]);
  assert.deepEqual(d.irAt(run, 1, 99), [30, 31, 32, 33, 34, 35, 36, 37]);
  assert.equal(d.irAt(run, 1, 10), null);
  assert.deepEqual(d.modeRuns(run, 0), [
    { mode: 0, t0: 32, t1: 64 },
    { mode: 1, t0: 96, t1: 96 },
  ]);
});
