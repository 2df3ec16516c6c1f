// The operator page: the daemon's state and prompt with its answers as buttons, the last shot, the
// session's progress grid, the catalogue, calibration runs and the session report. Live updates come
// from /api/events (Server-Sent Events); every state-changing request is a POST carrying the token.
'use strict';

const TOKEN = document.querySelector('meta[name="flarerig-token"]').content;
const state = { status: null, session: null, lastShot: null, pairs: [] };

// ---- small helpers ---------------------------------------------------------------------------------
function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}
const $ = (id) => document.getElementById(id);
const fmt = (v, d = 3) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toFixed(d)) : v ?? '');

async function getJson(url) {
  const r = await fetch(url, { credentials: 'same-origin' });
  const body = await r.json();
  if (!body.ok) throw new Error(body.error ? body.error.message : `HTTP ${r.status}`);
  return body.result;
}

async function call(method, params = {}) {
  showError('');
  try {
    const r = await fetch(`/api/${method}`, {
      method: 'POST', credentials: 'same-origin',
      headers: { 'Content-Type': 'application/json', 'X-Flarerig-Token': TOKEN },
      body: JSON.stringify(params),
    });
    const body = await r.json();
    if (!body.ok) { showError(`${method}: ${body.error.message}`); return null; }
    renderStatus(body.result);
    return body.result;
  } catch (e) {
    showError(`${method}: ${e.message}`);
    return null;
  }
}

function showError(text) {
  $('error').hidden = !text;
  $('error').textContent = text;
}

// ---- state, prompt and answers ------------------------------------------------------------------------
const ANSWER_LABEL = { confirm: 'Confirm', retake: 'Retake', regt: 'Re-shoot GT (regt)', skip: 'Skip', resume: 'Resume', abort: 'Abort' };

function renderStatus(st) {
  if (!st) return;
  state.status = st;
  const s = st.state || 'idle';
  $('state').textContent = s.replace('_', ' ');
  $('state').className = `state state-${s}`;
  $('state').dataset.state = s;
  $('progress').textContent = (st.session_id ? `session ${st.session_id} · ` : '') + (st.progress && st.progress.line ? st.progress.line : '');
  const prompt = st.prompt;
  let text = prompt ? prompt.text : { idle: 'No session: start one below.', running: 'Shooting… keep still.', done: 'Session done.', aborted: 'Session aborted.' }[s] || s;
  if (st.pause_requested && s === 'running') text += ' (pause requested: stops after this series)';
  if (st.fault) text = prompt ? prompt.text : `Device problem: ${st.fault}`;
  $('prompt-text').textContent = text;
  $('prompt-text').dataset.kind = prompt ? prompt.kind : s;

  const answers = $('answers');
  answers.replaceChildren();
  const options = prompt && prompt.options ? prompt.options.filter((o) => o !== 'abort' && o !== 'resume') : [];
  // The answer the prompt recommends is the one Enter picks in `session run`: first and marked here too.
  const recommended = prompt && prompt.default;
  if (recommended) options.sort((a, b) => (b === recommended) - (a === recommended));
  for (const o of options) {
    answers.append(el('button', { id: `answer-${o}`, 'data-answer': o, class: recommended ? (o === recommended ? 'recommended' : 'secondary') : '', onclick: () => answer(o) },
      ANSWER_LABEL[o] || o, o === recommended ? ' (recommended)' : ''));
  }
  $('confirm-form').hidden = !(prompt && prompt.kind === 'degrade');

  const active = ['running', 'awaiting_operator', 'paused', 'suspended'].includes(s);
  $('btn-pause').disabled = !['running', 'awaiting_operator'].includes(s) || st.pause_requested;
  $('btn-pause-now').disabled = !['running', 'awaiting_operator'].includes(s);
  $('btn-resume').disabled = !['paused', 'suspended'].includes(s);
  $('btn-abort').disabled = !active;
  $('start-form').hidden = active;

  renderSummary(st);
  const sid = st.session_id || null;
  if (!(st.mode === 'capture' && sid) && !state.session) $('grid').replaceChildren(el('p', { class: 'muted' }, 'No capture session yet: its grid shows here once one starts.'));
  if (st.mode === 'capture' && sid && sid !== state.session) {
    state.session = sid;
    refreshGrid();
  }
  if (st.last_shot && st.last_shot.capture_id && (!state.lastShot || state.lastShot.capture_id !== st.last_shot.capture_id)) renderShot(st.last_shot);
  if (sid && !$('report-session').value) $('report-session').value = sid;
}

function renderSummary(st) {
  const box = $('summary');
  box.replaceChildren();
  if (!st.summary) return;
  const sm = st.summary;
  const reasons = Object.entries(sm.rejected_reasons || {}).map(([r, n]) => `${r}: ${n}`).join(', ');
  box.append(el('h3', {}, 'Summary'),
    el('div', { class: 'summary-counts', id: 'summary-counts' },
      el('span', { class: 'ok' }, `${sm.accepted} accepted`), el('span', {}, `${sm.rejected} rejected`),
      el('span', {}, `worst shift ${fmt(sm.worst_accepted_shift_px)} px`)),
    reasons ? el('p', {}, `Rejections: ${reasons}`) : null,
    el('p', { class: 'muted' }, `${sm.files} files, ${(sm.bytes / 1e6).toFixed(1)} MB · next: `, el('code', {}, sm.next)));
}

async function answer(option) {
  if (option === 'confirm') {
    const params = {};
    if (!$('confirm-form').hidden) {
      if ($('degradation').value) params.degradation = $('degradation').value;
      if ($('note').value) params.note = $('note').value;
    }
    const r = await call('confirm', params);
    if (r) $('note').value = '';
    return;
  }
  await call(option);
}

// ---- pictures ------------------------------------------------------------------------------------------
// A capture's thumbnail with its light sources circled (positions from the catalogue, in frame pixels).
function captureFigure(captureId, caption, capture) {
  const img = el('img', { src: `/img/capture/${captureId}.jpg`, alt: caption, class: 'capture-thumb', 'data-capture': captureId });
  const fig = el('figure', {}, img, el('figcaption', {}, caption));
  const draw = (c) => {
    if (!c || !c.width || !c.light_sources) return;
    const ns = 'http://www.w3.org/2000/svg';
    const svg = document.createElementNS(ns, 'svg');
    svg.setAttribute('class', 'marks');
    svg.setAttribute('viewBox', `0 0 ${c.width} ${c.height}`);
    for (const s of c.light_sources) {
      const circle = document.createElementNS(ns, 'circle');
      circle.setAttribute('cx', s.x_px);
      circle.setAttribute('cy', s.y_px);
      circle.setAttribute('r', Math.max(c.width / 60, Math.sqrt(s.area_px / Math.PI) * 1.6));
      circle.setAttribute('fill', 'none');
      circle.setAttribute('stroke', '#ff4df0');
      circle.setAttribute('stroke-width', Math.max(1.5, c.width / 400));
      svg.append(circle);
    }
    fig.insertBefore(svg, fig.children[1]);
    fig.querySelector('figcaption').textContent = `${caption} · ${c.light_sources.length} light source(s) circled`;
  };
  if (capture) draw(capture);
  else getJson(`/api/catalog/capture/${captureId}`).then(draw).catch(() => {});
  return fig;
}

function numbersTable(rows) {
  return el('table', { class: 'numbers' }, rows.filter((r) => r[1] !== undefined && r[1] !== '').map(([k, v]) => el('tr', {}, el('td', {}, k), el('td', {}, v))));
}

function verdictBadge(v) { return el('span', { class: `verdict ${v}`, 'data-verdict': v }, v); }

async function renderShot(shot) {
  state.lastShot = shot;
  const view = $('shot-view');
  const box = el('div', { class: 'shot', 'data-capture': shot.capture_id, 'data-kind': shot.kind });
  if (shot.kind !== 'flare' || !shot.pair_id) {
    box.append(el('div', { class: 'images' }, captureFigure(shot.capture_id, `${shot.kind === 'gt' ? 'GT' : shot.kind} · capture ${shot.capture_id}`)),
      numbersTable([['file', shot.path], ['light sources', shot.light_sources], ['verdict', shot.verdict ? verdictBadge(shot.verdict) : undefined],
        ['reason', shot.reason]]));
    view.replaceChildren(box);
    return;
  }
  const verdict = shot.verdict || (shot.accepted ? 'static' : 'moved');
  box.append(el('p', {}, verdictBadge(verdict), ' ', shot.accepted ? 'accepted' : `rejected: ${shot.reason}`, shot.advice ? ` — ${shot.advice}` : ''));
  view.replaceChildren(box);
  let pair = null;
  try { pair = await getJson(`/api/catalog/pair/${shot.pair_id}`); } catch (e) { /* drawn without the GT */ }
  if (state.lastShot !== shot) return;
  box.append(pairImages(pair, shot.capture_id),
    numbersTable([['dx, dy', `${fmt(shot.dx)}, ${fmt(shot.dy)} px`], ['σ', `${fmt(shot.sigma_px)} px`], ['rotation', `${fmt(shot.rotation_deg, 4)}°`],
      ['confidence', fmt(shot.confidence, 2)], ['scene change', shot.scene_change ? 'yes' : 'no'], ['file', shot.path], ['pair', shot.pair_id]]));
}

// Flare beside its GT, and the static check drawn: the aligned difference with the tiles and the motion.
function pairImages(pair, flareId) {
  const figs = [];
  if (pair) figs.push(captureFigure(pair.gt_capture_id, `GT · capture ${pair.gt_capture_id}`, pair.gt));
  // The flare frame is marked with the GT's light sources: its own detections include the flare itself.
  figs.push(captureFigure(flareId, `flare · capture ${flareId} (GT's sources)`, pair ? pair.gt : undefined));
  if (pair) {
    figs.push(el('figure', {}, el('img', { src: `/img/pair/${pair.pair_id}/check.jpg`, alt: 'static check', class: 'check-image' }),
      el('figcaption', {}, 'difference (orange: light added, cyan: lost), tiles with their shifts, the motion')));
  }
  return el('div', { class: 'images pairfig' }, figs);
}

async function openPair(pairId) {
  const dialog = $('pair-dialog');
  $('pair-view').replaceChildren(el('p', { class: 'muted' }, 'loading…'));
  $('pair-title').textContent = `Pair ${pairId}`;
  if (!dialog.open) dialog.showModal();
  try {
    const p = await getJson(`/api/catalog/pair/${pairId}`);
    $('pair-title').replaceChildren(`Pair ${pairId} · scene ${p.scene ?? ''} · ${p.degradation || ''} `, verdictBadge(p.verdict));
    $('pair-view').replaceChildren(pairImages(p, p.flare_capture_id),
      numbersTable([['reason', p.reason], ['dx, dy', `${fmt(p.dx_px)}, ${fmt(p.dy_px)} px`], ['rotation', `${fmt(p.rotation_deg, 4)}°`],
        ['confidence', fmt(p.confidence, 2)], ['note', p.degradation_note], ['captured', p.captured_at], ['operator', p.operator]]));
  } catch (e) {
    $('pair-view').replaceChildren(el('p', { class: 'error' }, e.message));
  }
}

// ---- the progress grid: scenes x degradations x shots -----------------------------------------------
function cellClass(p) {
  if (p.verdict === 'accepted') return 'v-accepted';
  return /undetermined|cannot tell/i.test(p.reason || '') ? 'v-undetermined' : 'v-rejected';
}

async function refreshGrid() {
  const st = state.status;
  if (!st || !st.session_id || st.mode !== 'capture') return;
  let pairs = [];
  try { pairs = await getJson(`/api/catalog/pairs?session=${st.session_id}&verdict=all&limit=0`); } catch (e) { return; }
  state.pairs = pairs;
  const plan = st.plan || {};
  const scenes = plan.scenes || Math.max(1, ...pairs.map((p) => p.scene));
  const degs = plan.degradations || Math.max(1, ...pairs.map((p) => p.degradation_index));
  const shots = plan.shots || 1;
  const grid = el('div', { id: 'grid-inner' });
  const cur = st.progress || {};
  for (let s = 1; s <= scenes; ++s) {
    const row = el('div', { class: 'grid-scene', 'data-scene': s }, el('span', { class: 'label' }, `scene ${s}`));
    for (let d = 1; d <= degs; ++d) {
      const here = pairs.filter((p) => p.scene === s && p.degradation_index === d);
      const group = el('div', { class: 'grid-deg' }, el('span', { class: 'label' }, `d${d}${here.length ? ' ' + here[0].degradation : ''}`));
      for (const p of here) {
        group.append(el('button', { class: `cell ${cellClass(p)}`, title: `pair ${p.pair_id}: ${p.verdict}${p.reason ? ' — ' + p.reason : ''} (${fmt(p.shift_px)} px)`,
          'data-pair': p.pair_id, 'data-verdict': p.verdict, onclick: () => openPair(p.pair_id) }));
      }
      const accepted = here.filter((p) => p.verdict === 'accepted').length;
      const isCurrent = cur.scene === s && cur.degradation === d && !['done'].includes(cur.phase);
      // What is left of the plan is "to shoot" only where the session can still shoot it: before the
      // current position (or in a finished session) a shot with no accepted pair was skipped or not shot.
      const finished = ['done', 'aborted'].includes(st.state) || cur.phase === 'done';
      const past = finished || s < cur.scene || (s === cur.scene && d < cur.degradation);
      // In the current degradation the shots before the current one that have no accepted pair were skipped.
      const remaining = past ? 0 : isCurrent ? Math.max(1, shots - (cur.shot || 1) + 1) : shots;
      const skippedHere = Math.max(0, shots - accepted - remaining);
      for (let k = accepted; k < shots; ++k) {
        if (k - accepted < skippedHere) group.append(el('span', { class: 'cell v-skipped', title: st.state === 'aborted' ? 'not shot (session aborted)' : 'skipped: no accepted pair' }));
        else group.append(el('span', { class: `cell v-planned${isCurrent && k === accepted + skippedHere ? ' current' : ''}`, title: 'to shoot' }));
      }
      row.append(group);
    }
    grid.append(row);
  }
  $('grid').replaceChildren(grid);
}

// ---- live updates --------------------------------------------------------------------------------------
function connect() {
  const es = new EventSource('/api/events');
  es.onopen = () => { $('link').textContent = 'live'; $('link').className = 'link up'; };
  es.onerror = () => { $('link').textContent = 'reconnecting…'; $('link').className = 'link down'; };
  es.onmessage = (m) => {
    const ev = JSON.parse(m.data);
    if (ev.event === 'status') { renderStatus(ev); return; }
    if (ev.event === 'state' || ev.event === 'pause_requested') getJson('/api/status').then((st) => { renderStatus(st); refreshGrid(); }).catch(() => {});
    if (ev.event === 'shot' && ev.shot) { renderShot(ev.shot); refreshGrid(); }
    if (ev.event === 'shot_invalidated') refreshGrid();
    if (ev.event && ev.event.startsWith('calibration')) loadCalibrations();
  };
}

// ---- catalogue ------------------------------------------------------------------------------------------
function table(rows, columns, onRow) {
  return el('table', {}, el('tr', {}, columns.map((c) => el('th', {}, c.title || c.key))),
    rows.map((r) => el('tr', { class: onRow ? 'clickable' : '', onclick: onRow ? () => onRow(r) : undefined, 'data-id': r.pair_id ?? r.session_id ?? r.run_id ?? '' },
      columns.map((c) => el('td', {}, c.render ? c.render(r) : fmt(r[c.key]))))));
}

async function loadSessions() {
  try {
    const rows = await getJson('/api/catalog/sessions');
    $('sessions').replaceChildren(rows.length ? table(rows, [{ key: 'session_id', title: 'session' }, { key: 'operator' }, { key: 'status' }, { key: 'started_at', title: 'started' },
      { key: 'scenes' }, { key: 'captures' }, { key: 'pairs_accepted', title: 'accepted' }], (r) => openSession(r.session_id)) : el('p', { class: 'muted' }, 'No sessions yet.'));
  } catch (e) { $('sessions').replaceChildren(el('p', { class: 'error' }, e.message)); }
}

async function openSession(id) {
  const form = $('pair-filter');
  form.session.value = id;
  $('pairs-title').textContent = `Session ${id}: scenes and pairs`;
  try {
    const scenes = await getJson(`/api/catalog/scenes?session=${id}`);
    $('scenes').replaceChildren(table(scenes, [{ key: 'scene' }, { key: 'description' }, { key: 'degradations' }, { key: 'gt', title: 'GT shots' }, { key: 'flare', title: 'flare shots' }],
      (r) => { form.scene_id = r.scene_id; loadPairs(r.scene_id); }));
  } catch (e) { $('scenes').replaceChildren(el('p', { class: 'error' }, e.message)); }
  loadPairs();
}

async function loadPairs(sceneId) {
  const q = new URLSearchParams();
  for (const [k, v] of new FormData($('pair-filter')).entries()) if (v !== '') q.set(k, v);
  if (sceneId) q.set('scene', sceneId);
  try {
    const rows = await getJson(`/api/catalog/pairs?${q}`);
    const thumb = (id) => el('img', { class: 'thumb', src: `/img/capture/${id}.jpg`, alt: `capture ${id}`, loading: 'lazy' });
    $('pairs').replaceChildren(rows.length ? table(rows, [{ key: 'pair_id', title: 'pair' }, { key: 'session_id', title: 'session' }, { key: 'scene' },
      { key: 'degradation' }, { title: 'verdict', render: (r) => verdictBadge(r.verdict) }, { key: 'shift_px', title: 'shift px' }, { key: 'confidence' },
      { key: 'light_sources', title: 'sources' }, { title: 'GT', render: (r) => thumb(r.gt_capture_id) }, { title: 'flare', render: (r) => thumb(r.flare_capture_id) }],
    (r) => openPair(r.pair_id)) : el('p', { class: 'muted' }, 'No pair matches.'));
  } catch (e) { $('pairs').replaceChildren(el('p', { class: 'error' }, e.message)); }
}

// ---- calibration ----------------------------------------------------------------------------------------
// What `flarerig catalog calibration` prints first: the field radius (a bound when no point measured it)
// and the fitted d, from the run's summary.field_similarity.
const fieldOf = (run) => (run && run.summary && run.summary.field_similarity) || null;
function radiusText(f) {
  if (!f) return 'not analysed';
  if (typeof f.radius_px !== 'number') return `≥ ${fmt(f.threshold, 2)} over the whole field`;
  return f.radius_is_bound ? `< ${f.radius_px.toFixed(0)} px (bound)` : `${f.radius_px.toFixed(0)} px`;
}
function fieldLine(f) {
  if (!f) return 'Field similarity: not analysed (flarerig calibrate --reanalyse RUN).';
  const t = fmt(f.threshold, 2);
  let line = typeof f.radius_px !== 'number' ? `Field similarity ≥ ${t} over the whole measured field`
    : f.radius_is_bound ? `Field radius < ${f.radius_px.toFixed(0)} px: a bound — the nearest point, ${f.radius_px.toFixed(0)} px from the reference, is already below ${t}`
      + (typeof f.fit_radius_px === 'number' ? ` (the fit crosses it near ${f.fit_radius_px.toFixed(0)} px)` : '')
    : `Field radius ${f.radius_px.toFixed(0)} px: similarity ≥ ${t} within it` + (typeof f.radius_mm === 'number' ? ` (${f.radius_mm.toFixed(2)} mm on the sensor)` : '');
  line += f.declines ? ` · fitted d ${typeof f.fitted_d_mm === 'number' ? f.fitted_d_mm.toFixed(1) + ' mm' : 'n/a'}${f.knee_observed ? '' : ' (extrapolated)'}`
    : ' · no decline with distance (d ≈ 0)';
  return line + '.';
}

async function loadCalibrations() {
  try {
    const runs = await getJson('/api/catalog/calibrations');
    state.calibrations = runs;
    const columns = [{ key: 'id', title: 'run' }, { key: 'lens_state', title: 'lens state' }, { key: 'state' },
      { key: 'radius', title: 'field radius', render: (r) => radiusText(fieldOf(r)) },
      { key: 'fitted_d', title: 'fitted d', render: (r) => { const f = fieldOf(r); return f && typeof f.fitted_d_mm === 'number' ? `${f.fitted_d_mm.toFixed(1)} mm` : '-'; } },
      { key: 'points' }, { key: 'frames' }, { key: 'min_log_ncc', title: 'min log-NCC', render: (r) => fmt(r.min_log_ncc, 4) },
      { key: 'homography_rms_px', title: 'H rms px', render: (r) => fmt(r.homography_rms_px, 3) }, { key: 'started_at', title: 'started' }];
    $('calibrations').replaceChildren(runs.length ? table(runs, columns, (r) => openCalibration(r.id))
      : el('p', { class: 'muted' }, 'No calibration runs yet (flarerig calibrate).'));
  } catch (e) { $('calibrations').replaceChildren(el('p', { class: 'error' }, e.message)); }
}

async function openCalibration(id) {
  $('calibration-run').hidden = false;
  const run = (state.calibrations || []).find((r) => r.id === id);
  const f = fieldOf(run);
  $('calibration-title').textContent = `Run ${id}` + (run ? ` · ${run.lens_state} · ${run.state}` : '');
  $('calibration-field').textContent = fieldLine(f);
  $('calibration-flag').hidden = !(f && f.flagged && f.flag);
  $('calibration-flag').textContent = f && f.flag ? `Flagged: ${f.flag}` : '';
  $('heatmap').src = `/img/calibration/${id}/heatmap.png`;
  $('contact-sheet').src = `/img/calibration/${id}/contact_sheet.png`;
  try {
    const pts = await getJson(`/api/catalog/calibration/${id}`);
    const list = Array.isArray(pts) ? pts : pts.points || [];
    // The columns of `catalog calibration`, points numbered from 1 as `calibrate` prints them.
    const n = (k, d) => ({ key: k, render: (r) => fmt(r[k], d) });
    const columns = [{ key: 'idx', title: 'point', render: (r) => r.idx + 1 }, { ...n('plate_x_mm', 1), title: 'plate x mm' }, { ...n('plate_y_mm', 1), title: 'plate y mm' },
      { ...n('x_px', 1), title: 'x px' }, { ...n('y_px', 1), title: 'y px' }, { ...n('log_ncc', 4), title: 'log-NCC' }, { ...n('spectrum_ncc', 4), title: 'spectrum' },
      { ...n('ee50_px', 0), title: 'EE50 px' }, { ...n('ee80_px', 0), title: 'EE80 px' }, { ...n('streak_deg', 0), title: 'streak °' },
      { ...n('streak_coherence', 2), title: 'coherence' }, { key: 'reason' }];
    $('calibration-points').replaceChildren(list.length ? table(list, columns) : el('p', { class: 'muted' }, 'No points.'));
  } catch (e) { $('calibration-points').replaceChildren(el('p', { class: 'error' }, e.message)); }
}

// ---- report ---------------------------------------------------------------------------------------------
function showReport() {
  const id = $('report-session').value;
  if (!id) return;
  $('report-frame').src = `/report?session=${encodeURIComponent(id)}`;
  $('report-link').href = `/report?session=${encodeURIComponent(id)}`;
}

// ---- wiring ---------------------------------------------------------------------------------------------
function selectTab(name) {
  for (const b of document.querySelectorAll('button.tab')) b.classList.toggle('active', b.dataset.tab === name);
  for (const s of document.querySelectorAll('.tab-body')) s.hidden = s.id !== `tab-${name}`;
  if (name === 'catalog') { loadSessions(); loadPairs(); }
  if (name === 'calibration') loadCalibrations();
  if (name === 'report') showReport();
}

document.addEventListener('DOMContentLoaded', () => {
  for (const b of document.querySelectorAll('button.tab')) b.addEventListener('click', () => selectTab(b.dataset.tab));
  $('btn-pause').addEventListener('click', () => call('pause'));
  $('btn-pause-now').addEventListener('click', () => call('pause', { immediate: true }));
  $('btn-resume').addEventListener('click', () => call('resume'));
  $('btn-abort').addEventListener('click', () => {
    const reason = $('abort-reason').value.trim();
    if (!reason) { showError('abort: say why in the reason field (it is kept with the session)'); $('abort-reason').focus(); return; }
    call('abort', { reason });
  });
  $('confirm-form').addEventListener('submit', (e) => { e.preventDefault(); answer('confirm'); });
  $('start-form').addEventListener('submit', (e) => {
    e.preventDefault();
    call('start', { plan: { operator: $('start-operator').value, scenes: Number($('start-scenes').value), degradations: Number($('start-degradations').value),
      shots: Number($('start-shots').value), closing_gt: $('start-closing').checked } });
  });
  $('pair-filter').addEventListener('submit', (e) => { e.preventDefault(); loadPairs(); });
  $('btn-report').addEventListener('click', showReport);
  getJson('/api/status').then(renderStatus).catch((e) => showError(e.message));
  connect();
});
