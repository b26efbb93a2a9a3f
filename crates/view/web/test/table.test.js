// node --test crates/view/web/test/: the sweep index's sorting and filtering.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const t = require('../table.js');

const rows = [
  ['0000', '0.3', '1', '0.012', 'ok'],
  ['0001', '0.05', '2', '', 'failed'],
  ['0002', '0.3', '2', '0.009', 'ok'],
  ['0003', '1e-2', '1', 'NaN', 'ok'],
];

test('numbers sort numerically, text after them, empty cells last', () => {
  assert.deepEqual(t.sortRows(rows, 1, false), [3, 1, 0, 2]);
  assert.deepEqual(t.sortRows(rows, 1, true), [0, 2, 1, 3], 'stable among equals when reversed');
  // column 3: 0.009, 0.012, then text "NaN", the empty cell last both ways
  assert.deepEqual(t.sortRows(rows, 3, false), [2, 0, 3, 1]);
  assert.deepEqual(t.sortRows(rows, 3, true), [3, 0, 2, 1]);
  assert.deepEqual(t.sortRows(rows, 4, false), [1, 0, 2, 3]);
  assert.equal(t.cellNumber(' 2 '), 2);
  assert.equal(t.cellNumber('NaN'), null);
  assert.equal(t.cellNumber(''), null);
});

test('filters by a grid parameter value and by text', () => {
  const pass = (f, text) => rows.map((r, i) => (t.rowPasses(r, f, text) ? i : -1)).filter((i) => i >= 0);
  assert.deepEqual(pass({}, ''), [0, 1, 2, 3]);
  assert.deepEqual(pass({ 1: '0.3' }, ''), [0, 2]);
  assert.deepEqual(pass({ 1: '0.3', 2: '2' }, ''), [2]);
  assert.deepEqual(pass({ 1: '' }, 'FAIL'), [1]);
  assert.deepEqual(t.distinctValues(rows, 1), ['1e-2', '0.05', '0.3']);
});
