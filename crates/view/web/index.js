// wallfollow sweep index: the results table, sortable by any column and
// filterable by grid parameter; a row with a kept run opens its replay.
'use strict';

(function () {
  const data = JSON.parse(document.getElementById('wf-table').textContent);
  const $ = (id) => document.getElementById(id);
  const state = { col: 0, desc: false, filters: {}, text: '' };
  $('title').textContent = data.title;
  $('ident').textContent =
    data.rows.length + ' runs \u00b7 ' + data.links.filter((l) => l).length + ' replays \u00b7 viewer ' + data.viewer_version;

  const filters = $('filters');
  for (const p of data.params) {
    const col = data.columns.indexOf(p);
    if (col < 0) continue;
    const label = document.createElement('label');
    label.textContent = p + ' ';
    const sel = document.createElement('select');
    sel.dataset.param = p;
    const any = document.createElement('option');
    any.value = '';
    any.textContent = 'any';
    sel.appendChild(any);
    for (const v of distinctValues(data.rows, col)) {
      const o = document.createElement('option');
      o.value = v;
      o.textContent = v;
      sel.appendChild(o);
    }
    sel.addEventListener('change', () => {
      state.filters[col] = sel.value;
      render();
    });
    label.appendChild(sel);
    filters.appendChild(label);
  }
  const search = document.createElement('input');
  search.type = 'search';
  search.placeholder = 'text in any cell';
  search.addEventListener('input', () => {
    state.text = search.value;
    render();
  });
  filters.appendChild(search);

  const table = $('results');
  const head = document.createElement('tr');
  data.columns.forEach((c, i) => {
    const th = document.createElement('th');
    th.textContent = c;
    th.addEventListener('click', () => {
      state.desc = state.col === i ? !state.desc : false;
      state.col = i;
      render();
    });
    head.appendChild(th);
  });
  const thead = document.createElement('thead');
  thead.appendChild(head);
  const tbody = document.createElement('tbody');
  table.append(thead, tbody);

  function render() {
    head.querySelectorAll('th').forEach((th, i) => {
      th.className = i === state.col ? (state.desc ? 'desc' : 'asc') : '';
    });
    tbody.textContent = '';
    let shown = 0;
    for (const i of sortRows(data.rows, state.col, state.desc)) {
      const row = data.rows[i];
      if (!rowPasses(row, state.filters, state.text)) continue;
      shown++;
      const tr = document.createElement('tr');
      const link = data.links[i];
      row.forEach((cell, k) => {
        const td = document.createElement('td');
        if (k === 0 && link) {
          const a = document.createElement('a');
          a.href = link;
          a.textContent = cell;
          td.appendChild(a);
        } else {
          td.textContent = cell;
        }
        tr.appendChild(td);
      });
      if (link) {
        tr.className = 'link';
        tr.addEventListener('click', (e) => {
          if (e.target.tagName !== 'A') window.location.href = link;
        });
      }
      tbody.appendChild(tr);
    }
    $('count').textContent = shown + ' of ' + data.rows.length + ' runs shown';
  }
  render();
  window.wallfollowSweep = Object.freeze({
    rows: () => data.rows.length,
    shownRuns: () => Array.from(tbody.querySelectorAll('tr')).map((tr) => tr.cells[0].textContent),
  });
})();
