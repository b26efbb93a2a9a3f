// wallfollow sweep index: sorting and filtering the results table. Pure
// functions, no DOM (node --test: web/test/table.test.js).
'use strict';

/** A cell as a number if it reads as one (finite), else null. */
function cellNumber(s) {
  if (s === null || s === undefined) return null;
  const t = String(s).trim();
  if (t === '') return null;
  const v = Number(t);
  return Number.isFinite(v) ? v : null;
}

/**
 * Compares two cells: numbers numerically and before text, text by locale
 * order, empty cells last whatever the direction is left to the caller.
 */
function compareCells(a, b) {
  const x = cellNumber(a);
  const y = cellNumber(b);
  if (x !== null && y !== null) return x - y;
  if (x !== null) return -1;
  if (y !== null) return 1;
  return String(a).localeCompare(String(b));
}

/**
 * Row indices of `rows` sorted by column `col` (ascending, or descending with
 * `desc`), stable; empty cells always last.
 */
function sortRows(rows, col, desc) {
  const idx = rows.map((_, i) => i);
  idx.sort((i, j) => {
    const a = rows[i][col];
    const b = rows[j][col];
    const ea = a === '' || a === undefined;
    const eb = b === '' || b === undefined;
    if (ea !== eb) return ea ? 1 : -1;
    const c = ea ? 0 : compareCells(a, b);
    return (desc ? -c : c) || i - j;
  });
  return idx;
}

/** The distinct values of column `col`, sorted as the table sorts them. */
function distinctValues(rows, col) {
  const seen = Array.from(new Set(rows.map((r) => r[col])));
  return seen.sort(compareCells);
}

/**
 * Whether a row passes the filters: `filters` maps a column index to the value
 * it must equal (absent or '' for any), `text` must occur in some cell
 * (case-insensitive, '' for any).
 */
function rowPasses(row, filters, text) {
  for (const k of Object.keys(filters)) {
    const want = filters[k];
    if (want !== '' && want !== undefined && row[Number(k)] !== want) return false;
  }
  if (text) {
    const t = text.toLowerCase();
    if (!row.some((c) => String(c).toLowerCase().includes(t))) return false;
  }
  return true;
}

if (typeof module !== 'undefined') {
  module.exports = { cellNumber, compareCells, sortRows, distinctValues, rowPasses };
}
