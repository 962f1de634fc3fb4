// facecap studio page: draws the frame, the fitted CANDIDE-3 wireframe and the semantic points; sends the
// technician's edits to the JSON API of `facecap studio` (docs/studio.md) and redraws from its answers.
'use strict';

const SVGNS = 'http://www.w3.org/2000/svg';
const $ = (id) => document.getElementById(id);
const st = { session: null, index: 0, frame: null, edges: [], pending: null, inflight: 0, drag: null, take: null,
  worstPos: -1 };

// ---- requests: one at a time per kind of edit, the newest wins ------------------------------------------
// The studio's per-run token (embedded in the page by the server): required on every API call.
const TOKEN = document.querySelector('meta[name="facecap-token"]')?.content || '';
async function api(method, path, body) {
  const opt = { method, headers: { 'X-Facecap-Token': TOKEN } };
  if (method === 'POST') {
    opt.headers['Content-Type'] = 'application/json';
    opt.body = JSON.stringify(body === undefined ? {} : body);
  }
  const res = await fetch(path, opt);
  let data = null;
  try {
    data = await res.json();
  } catch (e) {
    data = { error: `${method} ${path}: HTTP ${res.status}, no JSON answer` };
  }
  if (!res.ok && !(data && data.error)) data = { error: `${method} ${path}: HTTP ${res.status}` };
  return { ok: res.ok, status: res.status, data };
}

function busy(delta) {
  st.inflight += delta;
  document.body.dataset.busy = st.inflight > 0 || st.pending ? '1' : '0';
}

function showError(text) {
  const e = $('error');
  e.textContent = text || '';
  e.hidden = !text;
}

// Queue an edit of the current frame; while one is on the wire only the newest waiting one is kept.
function submit(path, body) {
  st.pending = { index: st.index, path, body };
  busy(0);
  pump();
}

async function pump() {
  if (st.inflight > 0 || !st.pending) return;
  const job = st.pending;
  st.pending = null;
  busy(+1);
  try {
    const r = await api('POST', `/api/frame/${job.index}/${job.path}`, job.body);
    if (job.index === st.index) {
      if (r.ok) {
        showError('');
        if (!st.drag) setFrame(r.data);
        else {
          // Mid-drag: keep the point under the pointer, redraw the rest.
          const keep = st.frame.targets[st.drag.i];
          st.frame = r.data;
          st.frame.targets[st.drag.i] = keep;
          drawMesh();
          drawPoints();
        }
      } else {
        showError(r.data.error);
      }
    }
  } catch (e) {
    showError(`the studio server does not answer (${e.message})`);
  } finally {
    busy(-1);
    pump();
  }
}

// ---- drawing ----------------------------------------------------------------------------------------------
function el(name, attrs) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  return e;
}

function buildEdges(faces) {
  const seen = new Set();
  const edges = [];
  for (const f of faces)
    for (const [a, b] of [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]]) {
      const key = a < b ? `${a},${b}` : `${b},${a}`;
      if (!seen.has(key)) seen.add(key), edges.push([a, b]);
    }
  return edges;
}

function drawMesh() {
  const v = st.frame.vertices;
  let d = '';
  for (const [a, b] of st.edges) d += `M${v[a][0]} ${v[a][1]}L${v[b][0]} ${v[b][1]}`;
  $('mesh').setAttribute('d', d);
}

function drawPoints() {
  const f = st.frame;
  const links = $('links'), mps = $('modelpoints'), hs = $('handles');
  links.replaceChildren();
  mps.replaceChildren();
  if (!st.drag) hs.replaceChildren();
  st.session.points.forEach((p, i) => {
    const t = f.targets[i], m = f.model_points[i];
    if (t.pinned) links.appendChild(el('line', { x1: m[0], y1: m[1], x2: t.x, y2: t.y }));
    mps.appendChild(el('circle', { cx: m[0], cy: m[1], r: 1.8 }));
    if (st.drag) {
      if (i !== st.drag.i && hs.children[i]) hs.children[i].setAttribute('cx', t.x), hs.children[i].setAttribute('cy', t.y);
      return;
    }
    const h = el('circle', { cx: t.x, cy: t.y, r: 5, 'data-point': p.name, 'data-index': i,
      class: (t.pinned ? 'pinned ' : '') + (p.scored ? 'scored' : '') });
    const title = el('title', {});
    title.textContent = `${p.name} (FGNet ${p.landmark})${t.pinned ? ', pinned' : ''}`;
    h.appendChild(title);
    h.addEventListener('pointerdown', startDrag);
    hs.appendChild(h);
  });
  const pinned = f.targets.filter((t) => t.pinned).length;
  $('pinned-count').textContent = String(pinned);
  $('energy').textContent = f.energy.toFixed(1);
}

const POSE = [
  { key: 'rx', label: 'rx pitch (°)', min: -45, max: 45, step: 0.1 },
  { key: 'ry', label: 'ry yaw (°)', min: -60, max: 60, step: 0.1 },
  { key: 'rz', label: 'rz roll (°)', min: -45, max: 45, step: 0.1 },
  { key: 'scale', label: 'scale (px/unit)', min: 10, max: 600, step: 0.5 },
  { key: 'tx', label: 'tx (px)', min: 0, max: 2000, step: 0.5 },
  { key: 'ty', label: 'ty (px)', min: 0, max: 2000, step: 0.5 },
];

function makeSlider(parent, id, label, min, max, step, onInput) {
  const row = document.createElement('label');
  row.className = 'slider';
  const name = document.createElement('span');
  name.textContent = label;
  const input = document.createElement('input');
  Object.assign(input, { type: 'range', id, min, max, step });
  const value = document.createElement('span');
  value.className = 'value';
  value.id = `${id}-value`;
  input.addEventListener('input', () => {
    value.textContent = input.value;
    onInput();
  });
  row.append(name, input, value);
  parent.appendChild(row);
  return input;
}

function buildSliders() {
  const pose = $('pose-sliders'), aus = $('au-sliders');
  for (const p of POSE) makeSlider(pose, `slider-${p.key}`, p.label, p.min, p.max, p.step, sendParams);
  st.session.aus.forEach((a, k) => {
    const s = makeSlider(aus, `slider-${a.key}`, a.name || a.key, -1.5, 1.5, 0.01, sendParams);
    s.dataset.au = k;
  });
}

function setSliders(params, width, height) {
  for (const p of POSE) {
    const s = $(`slider-${p.key}`);
    if (p.key === 'tx') s.max = width;
    if (p.key === 'ty') s.max = height;
    s.value = params[p.key];
    $(`slider-${p.key}-value`).textContent = (+params[p.key]).toFixed(p.step < 0.5 ? 1 : 1);
  }
  st.session.aus.forEach((a, k) => {
    $(`slider-${a.key}`).value = params.alpha[k];
    $(`slider-${a.key}-value`).textContent = (+params.alpha[k]).toFixed(2);
  });
}

function sendParams() {
  if (!st.frame || st.frame.error) return;
  const params = { alpha: [] };
  for (const p of POSE) params[p.key] = parseFloat($(`slider-${p.key}`).value);
  st.session.aus.forEach((a) => params.alpha.push(parseFloat($(`slider-${a.key}`).value)));
  submit('params', { params });
}

function setFrame(f) {
  st.frame = f;
  const svg = $('canvas');
  $('frame-label').textContent = `${f.index + 1} / ${st.session.frames.length}: ${f.stem}`;
  const status = $('status');
  status.textContent = f.status;
  status.className = f.status;
  st.session.frames[f.index].status = f.status;
  updateList();
  if (st.take) showTakeFrame(f);
  if (f.error) {
    showError(`${f.stem}: ${f.error}`);
    $('message').hidden = true;
    $('frame').removeAttribute('href');
    $('mesh').setAttribute('d', '');
    for (const g of ['links', 'modelpoints', 'handles']) $(g).replaceChildren();
    $('source').textContent = '-';
    $('energy').textContent = '-';
    return;
  }
  svg.setAttribute('width', f.width);
  svg.setAttribute('height', f.height);
  svg.setAttribute('viewBox', `-0.5 -0.5 ${f.width} ${f.height}`);
  const img = $('frame');
  img.setAttribute('width', f.width);
  img.setAttribute('height', f.height);
  const href = `/api/frame/${f.index}/image?token=${TOKEN}`;
  if (img.getAttribute('href') !== href) img.setAttribute('href', href);
  const m = $('message');
  m.textContent = f.message || '';
  m.hidden = !f.message;
  $('source').textContent = f.source;
  $('saved').textContent = f.saved ? 'saved files exist in the fit folder' : '';
  drawMesh();
  drawPoints();
  setSliders(f.params, f.width, f.height);
}


// ---- reviewing a tracked take: timeline, scrubbing, the worst frames, adding to the training set ---------
const STATE_CLASS = { tracking: 'tracking', recovering: 'recovering', lost: 'lost' };

function quality(fr) {
  return fr.relative === null || fr.relative === undefined ? '-' : fr.relative.toFixed(2);
}

// One bar per frame: height the relative residual on a log scale (1 = as in training), colour the state.
function drawTimeline() {
  const frames = st.take.frames;
  const n = frames.length, H = 64;
  const svg = $('timeline');
  svg.setAttribute('viewBox', `0 0 ${n} ${H}`);
  svg.setAttribute('preserveAspectRatio', 'none');
  const rel = frames.map((fr) => fr.relative).filter((r) => r !== null && r > 0);
  const lo = Math.log10(Math.min(1, ...rel)), hi = Math.log10(Math.max(10, ...rel));
  const bars = $('bars'), marks = $('added-marks');
  bars.replaceChildren();
  marks.replaceChildren();
  frames.forEach((fr, i) => {
    const fitted = fr.relative !== null && fr.relative > 0;
    const h = fitted ? 6 + (H - 12) * (Math.log10(fr.relative) - lo) / (hi - lo) : H - 6;
    const r = el('rect', { x: i + 0.1, y: H - h, width: 0.8, height: h, 'data-index': i,
      class: fitted ? STATE_CLASS[fr.state] || 'nofit' : 'nofit' });
    const title = el('title', {});
    title.textContent = `${fr.stem}: ${fr.state}, view ${fr.view}, quality ${quality(fr)}${fr.added ? ', added' : ''}`;
    r.appendChild(title);
    r.addEventListener('click', () => load(i));
    bars.appendChild(r);
    if (fr.added) marks.appendChild(el('rect', { x: i + 0.2, y: 0, width: 0.6, height: 4, 'data-index': i }));
  });
  const cursor = $('cursor');
  cursor.setAttribute('x1', st.index + 0.5);
  cursor.setAttribute('x2', st.index + 0.5);
}

function showTakeFrame(f) {
  const fr = st.take.frames[f.index];
  if (f.track) Object.assign(fr, f.track);
  $('scrub').value = f.index;
  $('take-label').textContent = `${f.index + 1} / ${st.take.frames.length}: ${f.stem} · ${fr.state} · quality ` +
    `${quality(fr)}${fr.added ? ' · in the training set' : ''}`;
  const li = $('frames').children[f.index];
  if (li) li.querySelector('.track').textContent = ` ${fr.state} ${quality(fr)}${fr.added ? ' +' : ''}`;
  drawTimeline();
}

function nextWorst() {
  const worst = st.take.worst;
  if (!worst.length) return;
  st.worstPos = (st.worstPos + 1) % worst.length;
  load(worst[st.worstPos]);
}

async function addToTraining() {
  if (!st.frame || st.frame.error) return;
  busy(+1);
  try {
    const r = await api('POST', `/api/frame/${st.index}/add`);
    if (!r.ok) {
      showError(r.data.error);
      return;
    }
    showError('');
    setFrame(r.data);
    $('saved').textContent = `${r.data.stem} added: the training set has ${r.data.training.length} frames`;
  } finally {
    busy(-1);
  }
}

function setupTake(take) {
  st.take = take;
  $('take').hidden = false;
  $('take-keys').hidden = false;
  $('where').textContent = `${take.kind} ${take.path} (model ${take.model}) → ${st.session.out}`;
  const scrub = $('scrub');
  scrub.max = take.frames.length - 1;
  scrub.addEventListener('input', () => load(+scrub.value));
  $('worst').onclick = nextWorst;
  $('add').onclick = addToTraining;
  $('train').textContent = 'train on the training set';
  drawTimeline();
}

// ---- dragging a point -------------------------------------------------------------------------------------
function toImage(evt) {
  const svg = $('canvas');
  const pt = svg.createSVGPoint();
  pt.x = evt.clientX;
  pt.y = evt.clientY;
  return pt.matrixTransform(svg.getScreenCTM().inverse());
}

function targetsBody() {
  return { targets: st.frame.targets.map((t) => ({ x: t.x, y: t.y, pinned: t.pinned })) };
}

function startDrag(evt) {
  evt.preventDefault();
  const h = evt.target;
  const i = +h.dataset.index;
  const p = toImage(evt);
  const t = st.frame.targets[i];
  // Keep the grab offset: the point moves by exactly the pointer's movement.
  st.drag = { i, h, dx: t.x - p.x, dy: t.y - p.y };
  h.setPointerCapture(evt.pointerId);
  h.addEventListener('pointermove', moveDrag);
  h.addEventListener('pointerup', endDrag, { once: true });
}

function moveDrag(evt) {
  if (!st.drag) return;
  const p = toImage(evt);
  const d = st.drag;
  const t = st.frame.targets[d.i];
  t.x = p.x + d.dx;
  t.y = p.y + d.dy;
  t.pinned = true;
  d.h.setAttribute('cx', t.x);
  d.h.setAttribute('cy', t.y);
  d.h.classList.add('pinned');
  submit('fit', targetsBody());  // live: the fit follows while dragging
}

function endDrag(evt) {
  const d = st.drag;
  if (!d) return;
  moveDrag(evt);
  d.h.removeEventListener('pointermove', moveDrag);
  st.drag = null;
  submit('fit', targetsBody());  // the final fit to where the point was let go
}

// ---- dragging the mesh: a drag on the frame (not on a point) moves the whole fit (tx, ty) ----------------
function startMeshDrag(evt) {
  if (evt.target.closest('#handles') || !st.frame || st.frame.error) return;
  evt.preventDefault();
  const p = toImage(evt);
  st.meshDrag = { x: p.x, y: p.y, tx: st.frame.params.tx, ty: st.frame.params.ty };
  const svg = $('canvas');
  svg.setPointerCapture(evt.pointerId);
  const move = (e) => {
    const q = toImage(e);
    const d = st.meshDrag;
    $('slider-tx').value = d.tx + q.x - d.x;
    $('slider-ty').value = d.ty + q.y - d.y;
    sendParams();
  };
  svg.addEventListener('pointermove', move);
  svg.addEventListener('pointerup', (e) => {
    move(e);
    svg.removeEventListener('pointermove', move);
    st.meshDrag = null;
  }, { once: true });
}

// ---- frames, status, save, train ---------------------------------------------------------------------------
function updateList() {
  const ol = $('frames');
  st.session.frames.forEach((fr, i) => {
    const li = ol.children[i];
    li.className = `${fr.status}${i === st.index ? ' current' : ''}`;
  });
}

async function load(index) {
  const n = st.session.frames.length;
  st.index = Math.max(0, Math.min(n - 1, index));
  st.pending = null;
  busy(+1);
  try {
    const r = await api('GET', `/api/frame/${st.index}`);
    if (r.data.index === st.index) {
      if (!r.ok && !r.data.stem) showError(r.data.error);
      else {
        if (r.ok) showError('');
        setFrame(r.data);
      }
    }
  } catch (e) {
    showError(`the studio server does not answer (${e.message})`);
  } finally {
    busy(-1);
  }
}

async function setStatus(status) {
  busy(+1);
  try {
    const r = await api('POST', `/api/frame/${st.index}/status`, { status });
    if (r.ok) showError(''), setFrame(r.data);
    else showError(r.data.error);
  } finally {
    busy(-1);
  }
}

async function save() {
  busy(+1);
  try {
    const r = await api('POST', '/api/save');
    if (r.ok) {
      showError('');
      $('saved').textContent = `saved ${r.data.saved.length} accepted frame(s) to ${r.data.out}`;
    } else showError(r.data.error);
  } finally {
    busy(-1);
  }
}

function showTrain(t) {
  let text = `training ${t.name}: ${t.state}`;
  if (t.state === 'done') {
    text += ` in ${t.seconds.toFixed(1)} s on ${t.frames.length} frames, wrote ${t.model}`;
    text += ` (${t.views.map((v) => `view ${v.yaw}: ${v.images} images`).join(', ')})`;
  }
  if (t.message) text += ` — ${t.message}`;
  $('train-state').textContent = text;
  const tab = $('residuals');
  tab.replaceChildren();
  if (!t.residuals.length) return;
  const head = document.createElement('tr');
  head.innerHTML = '<th>frame</th><th>view</th><th>residual ||r||²</th><th>relative</th>';
  tab.appendChild(head);
  for (const r of t.residuals) {
    const tr = document.createElement('tr');
    for (const v of [r.stem, r.view.toFixed(0), r.residual.toExponential(2), r.relative.toFixed(3)]) {
      const td = document.createElement('td');
      td.textContent = v;
      tr.appendChild(td);
    }
    tab.appendChild(tr);
  }
}

async function train() {
  busy(+1);
  try {
    const r = await api('POST', '/api/train', { name: $('model-name').value });
    if (!r.ok) {
      showError(r.data.error);
      return;
    }
    showError('');
    $('train-state').textContent = `training ${$('model-name').value}: running on ${r.data.frames} frames`;
    for (;;) {
      await new Promise((ok) => setTimeout(ok, 500));
      const s = await api('GET', '/api/train');
      if (s.data.state !== 'running') {
        showTrain(s.data);
        if (s.data.state === 'failed') showError(s.data.message);
        break;
      }
      $('train-state').textContent = `training ${s.data.name}: running — ${s.data.log.trim().split('\n').pop() || ''}`;
    }
  } finally {
    busy(-1);
  }
}

function onKey(evt) {
  const t = evt.target;
  if (t && t.tagName === 'INPUT' && t.type !== 'range') return;
  if (evt.ctrlKey || evt.metaKey || evt.altKey) return;
  const k = evt.key;
  if (k === 'n') load(st.index + 1);
  else if (k === 'p') load(st.index - 1);
  else if (k === 'a') setStatus('accepted');
  else if (k === 'r') setStatus('rejected');
  else if (k === 's') save();
  else if (k === 'Escape') submit('reset', {});
  else if (st.take && k === 'w') nextWorst();
  else if (st.take && k === 't') addToTraining();
  else if (st.take && (k === 'ArrowRight' || k === 'ArrowLeft') && !(t && t.type === 'range'))
    load(st.index + (k === 'ArrowRight' ? 1 : -1));
  else return;
  evt.preventDefault();
}

async function main() {
  busy(+1);
  try {
    const r = await api('GET', '/api/session');
    if (!r.ok) {
      showError(r.data.error);
      return;
    }
    st.session = r.data;
    st.edges = buildEdges(st.session.faces);
    $('where').textContent = `${st.session.sequence} → ${st.session.out}`;
    const ol = $('frames');
    st.session.frames.forEach((fr, i) => {
      const li = document.createElement('li');
      li.textContent = fr.stem;
      const tr = document.createElement('span');
      tr.className = 'track';
      if (st.session.take) tr.textContent = ` ${st.session.take.frames[i].state} ${quality(st.session.take.frames[i])}`;
      li.appendChild(tr);
      li.addEventListener('click', () => load(i));
      ol.appendChild(li);
    });
    buildSliders();
    if (st.session.mode === 'take') setupTake(st.session.take);
    $('prev').onclick = () => load(st.index - 1);
    $('next').onclick = () => load(st.index + 1);
    $('accept').onclick = () => setStatus('accepted');
    $('reject').onclick = () => setStatus('rejected');
    $('reset').onclick = () => submit('reset', {});
    $('save').onclick = save;
    $('train').onclick = train;
    $('canvas').addEventListener('pointerdown', startMeshDrag);
    document.addEventListener('keydown', onKey);
    await load(0);
    document.body.dataset.ready = '1';
  } catch (e) {
    showError(`the studio server does not answer (${e.message})`);
  } finally {
    busy(-1);
  }
}

main();
