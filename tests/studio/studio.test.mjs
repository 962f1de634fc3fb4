// Headless Chromium test of `facecap studio` (issue 10): Debian chromium driven by playwright-core.
// Usage: node studio.test.mjs FACECAP_BIN WORKDIR   (env FACECAP_DATA; FACECAP_STUDIO_SCREENSHOTS=DIR keeps
// the screenshots there, e.g. docs/studio). Prints PASS, or FAIL: / SKIPPED: with the reason.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { apiGet, check, evalErrors, fail, outcome, launchBrowser, loadChromium, readPts, pageTools, skip, startStudio as start, stem, stopStudio } from './harness.mjs';

const [bin, work] = process.argv.slice(2);
const data = process.env.FACECAP_DATA;

if (!bin || !work) fail('usage: studio.test.mjs FACECAP_BIN WORKDIR');
if (!data || !fs.existsSync(path.join(data, 'talking_face/images'))) skip(`${data}/talking_face not found`);
const chromium = loadChromium();

const tf = path.join(data, 'talking_face');
// Float32 GSA: 9 global values, then the shape units and the animation units with their counts.
const readGsa = (file) => {
  const nums = fs.readFileSync(file, 'utf8').split('\n').filter((l) => l.trim() && !l.startsWith('#'))
    .join(' ').trim().split(/\s+/).map(Number);
  const nShape = nums[9];
  const shape = nums.slice(10, 10 + nShape);
  const nAu = nums[10 + nShape];
  return { global: nums.slice(0, 9), shape, animation: nums.slice(11 + nShape, 11 + nShape + nAu) };
};

fs.rmSync(work, { recursive: true, force: true });
const seq = path.join(work, 'seq');
const fit = path.join(work, 'fit');
const shots = process.env.FACECAP_STUDIO_SCREENSHOTS || path.join(work, 'screenshots');
for (const d of [`${seq}/images`, `${seq}/points`, `${work}/adapt/images`, `${work}/adapt/points`, shots])
  fs.mkdirSync(d, { recursive: true });
// Frames 0, 40, 80, 120 pre-fitted by `facecap adapt` (as a first pass would leave them); frame 160 without
// a fit; frame 200 a truncated JPEG; a blank (uniform grey) frame.
const pre = [0, 40, 80, 120], fresh = 160, corrupt = 200;
for (const i of [...pre, fresh, corrupt]) {
  fs.symlinkSync(`${tf}/points/${stem(i)}.pts`, `${seq}/points/${stem(i)}.pts`);
  if (i !== corrupt) fs.symlinkSync(`${tf}/images/${stem(i)}.jpg`, `${seq}/images/${stem(i)}.jpg`);
}
for (const i of pre) {
  fs.symlinkSync(`${tf}/images/${stem(i)}.jpg`, `${work}/adapt/images/${stem(i)}.jpg`);
  fs.symlinkSync(`${tf}/points/${stem(i)}.pts`, `${work}/adapt/points/${stem(i)}.pts`);
}
fs.writeFileSync(`${seq}/images/${stem(corrupt)}.jpg`, fs.readFileSync(`${tf}/images/${stem(corrupt)}.jpg`).subarray(0, 3000));
fs.writeFileSync(`${seq}/images/zz_blank.pgm`, Buffer.concat([Buffer.from('P5\n720 576\n255\n'), Buffer.alloc(720 * 576, 128)]));
execFileSync(bin, ['adapt', '--sequence', `${work}/adapt`, '--out', fit, '--no-overlays'], { stdio: 'ignore' });

const errors = (stems) => evalErrors(bin, work, seq, fit, stems);
const startStudio = (args) => start(bin, args);
// A raw HTTP request (any path bytes and headers, as curl --path-as-is or a hostile page would send).
function raw(url, method, path, headers = {}, body = '') {
  const u = new URL(url);
  return new Promise((ok, ko) => {
    const req = http.request({ host: u.hostname, port: u.port, method, path, headers, setHost: !('Host' in headers) }, (res) => {
      let data = '';
      res.on('data', (d) => { data += d; });
      res.on('end', () => ok({ status: res.statusCode, type: res.headers['content-type'] || '', body: data }));
    });
    req.on('error', ko);
    req.end(body);
  });
}
const browser = await launchBrowser(chromium, work, { width: 1200, height: 900 });
let studio = null;
await outcome(browser, () => studio, async () => {
  const page = browser.pages()[0] || (await browser.newPage());
  const { errors: pageErrors, idle, key, shot, dragOnto } = pageTools(page, shots);
  const getJson = (u) => apiGet(studio, u);
  const post = (u, body) => fetch(studio.url + u,
    { method: 'POST', headers: { 'Content-Type': 'application/json', 'X-Facecap-Token': studio.token }, body });

  studio = await startStudio(['--sequence', seq, '--out', fit]);
  await page.goto(studio.url);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 60000 });
  await idle();
  const session = await getJson('api/session');
  const names = session.points.map((p) => p.name);
  const frameIndex = (s) => session.frames.findIndex((f) => f.stem === s);
  check(session.frames.length === 7, `7 frames in the studio (${session.frames.map((f) => f.stem).join(' ')})`);
  check((await page.textContent('#frame-label')).includes(stem(0)), 'the page shows the first frame');
  check(await page.locator('#handles circle').count() === names.length, `${names.length} draggable semantic points drawn`);
  check((await page.getAttribute('#mesh', 'd')).split('M').length > 200, 'the wireframe is drawn');
  await shot('studio-frame.png');

  // Accept the pre-fitted frames (a, n), save (s): the baseline fit error of frame 0.
  for (let k = 0; k < pre.length; ++k) {
    await key('a');
    check((await page.textContent('#status')) === 'accepted', `${stem(pre[k])} accepted with the a key`);
    await key('n');
  }
  check((await page.textContent('#frame-label')).includes(stem(fresh)), 'n moved to the next frame');
  await key('a');  // frame 160 as first placed (the mean model, no fit yet): its baseline
  await key('s');
  let err = errors([stem(0), stem(fresh)]);
  const base0 = err[stem(0)], baseFresh = err[stem(fresh)];
  check(base0 > 0 && base0 < 0.03, `baseline error of ${stem(0)} (adapt fit) ${base0.toFixed(4)}`);
  check(baseFresh > 0.1, `baseline error of ${stem(fresh)} (mean model at the centre) ${baseFresh.toFixed(4)}`);
  await key('r');  // not a training frame as placed
  check((await page.textContent('#status')) === 'rejected', `${stem(fresh)} rejected with the r key`);

  // Train: a model name with path characters is refused in the page, then a good name trains.
  await page.fill('#model-name', '../evil');
  await page.click('#train');
  await idle();
  check((await page.textContent('#error')).includes('path characters'), `bad model name refused: "${await page.textContent('#error')}"`);
  check(!fs.existsSync(path.join(work, 'evil.fcm')), 'nothing written outside the fit folder');
  await page.fill('#model-name', 'tf_actor');
  await page.click('#train');
  await page.waitForFunction(() => /: (done|failed)/.test(document.getElementById('train-state').textContent), null,
    { timeout: 600000 });
  check((await page.textContent('#train-state')).includes('done'), `training: ${await page.textContent('#train-state')}`);
  const rows = await page.locator('#residuals tr').count();
  check(rows === 1 + pre.length, `a residual row per training frame (${rows - 1})`);
  check(fs.existsSync(`${fit}/tf_actor.fcm`), 'the model bundle was written into the fit folder');
  await shot('studio-train.png', { fullPage: true });

  // Frame 0: drag the chin 30 px down (away from the truth), raise an AU slider, save.
  for (let k = 0; k < pre.length; ++k) await key('p');
  check((await page.textContent('#frame-label')).includes(stem(0)), 'p went back to frame 0');
  const chin = names.indexOf('chin');
  const before = (await getJson('api/frame/0')).targets[chin];
  const e0 = (await getJson('api/frame/0')).energy;
  const box = await page.locator('#handles circle[data-point="chin"]').boundingBox();
  const x0 = box.x + box.width / 2, y0 = box.y + box.height / 2;
  await page.mouse.move(x0, y0);
  await page.mouse.down();
  await page.mouse.move(x0, y0 + 30, { steps: 10 });
  await page.mouse.up();
  await idle();
  const afterDrag = await getJson('api/frame/0');
  check(afterDrag.targets[chin].pinned, 'the dragged chin is pinned');
  check(afterDrag.energy > e0, `the energy is shown and rose (${e0.toFixed(1)} -> ${afterDrag.energy.toFixed(1)} px²)`);
  check(+(await page.textContent('#energy')) === +afterDrag.energy.toFixed(1), 'the page shows the energy');
  const modelChinBefore = (await getJson('api/frame/0')).model_points[chin];
  check(modelChinBefore[1] > before.y + 5, `the fit followed the drag (model chin y ${modelChinBefore[1].toFixed(1)}, was ${before.y.toFixed(1)})`);
  const au = session.aus.find((a) => a.key === 'AUV3') || session.aus[0];
  const slider = page.locator(`#slider-${au.key}`);
  const meshBefore = await page.getAttribute('#mesh', 'd');
  await slider.focus();
  for (let k = 0; k < 20; ++k) await page.keyboard.press('ArrowRight');
  await idle();
  const sliderValue = parseFloat(await slider.inputValue());
  check((await page.getAttribute('#mesh', 'd')) !== meshBefore, `the mesh follows the ${au.key} slider (${sliderValue})`);
  await shot('studio-edit.png');
  await key('s');
  const pts0 = readPts(`${fit}/${stem(0)}.pts`);
  check(pts0.length === 68, '.pts holds the 68-point FGNet layout');
  const lmChin = session.points[chin].landmark;
  check(Math.abs(pts0[lmChin][0] - before.x) < 0.05 && Math.abs(pts0[lmChin][1] - (before.y + 30)) < 0.05,
    `.pts: the chin moved by the dragged (0, 30) px: (${before.x.toFixed(2)}, ${before.y.toFixed(2)}) -> ` +
    `(${pts0[lmChin][0].toFixed(2)}, ${pts0[lmChin][1].toFixed(2)})`);
  const gsa0 = readGsa(`${fit}/${stem(0)}.gsa`);
  check(Math.abs(gsa0.animation[au.index] - sliderValue) < 1e-6, `.gsa: ${au.key} = ${gsa0.animation[au.index]} = the slider's ${sliderValue}`);
  err = errors([stem(0)]);
  check(err[stem(0)] > base0 + 0.003, `dragging away from the truth raised the error of ${stem(0)}: ${base0.toFixed(4)} -> ${err[stem(0)].toFixed(4)}`);

  // Frame 160: drag six points onto their ground-truth positions: the error falls.
  for (let k = 0; k < pre.length; ++k) await key('n');
  check((await page.textContent('#frame-label')).includes(stem(fresh)), 'at frame 160');
  const truth = readPts(`${tf}/points/${stem(fresh)}.pts`);
  const moves = ['right_eye_outer', 'left_eye_outer', 'right_mouth_corner', 'left_mouth_corner', 'nose_tip', 'chin'];
  await dragOnto(getJson, session, frameIndex(stem(fresh)), moves, truth, 12);
  await key('a');
  await shot('studio-placed.png');
  await key('s');
  const ptsF = readPts(`${fit}/${stem(fresh)}.pts`);
  for (const name of moves) {
    const lm = session.points[names.indexOf(name)].landmark;
    check(Math.hypot(ptsF[lm][0] - truth[lm][0], ptsF[lm][1] - truth[lm][1]) < 0.05, `.pts: ${name} at the dragged position`);
  }
  err = errors([stem(fresh)]);
  // Each drag refits from the previous fit and the page drops the moves that arrive while a fit runs, so the
  // end point depends on timing: below 0.08 on an idle host, 0.0841 under ASan on a loaded CI host.
  check(err[stem(fresh)] < baseFresh / 4 && err[stem(fresh)] < 0.1,
    `dragging points onto the truth lowered the error of ${stem(fresh)}: ${baseFresh.toFixed(4)} -> ${err[stem(fresh)].toFixed(4)}`);
  // Round trip: a new studio on the same folder reads the saved fit and points back.
  const saved = await getJson(`api/frame/${frameIndex(stem(fresh))}`);

  // Bad input: a corrupt frame, malformed JSON, a frame that does not exist; the server keeps running.
  await key('n');
  check((await page.textContent('#frame-label')).includes(stem(corrupt)), 'at the corrupt frame');
  const shown = await page.textContent('#error');
  check(/franck_00200\.jpg/.test(shown) && !(await page.isHidden('#error')), `corrupt frame reported in the page: "${shown}"`);
  await shot('studio-corrupt.png');
  let r = await post(`api/frame/0/fit`, '{"targets": [1, 2');
  check(r.status === 400 && (await r.json()).error.includes('malformed JSON'), 'malformed JSON: 400 with a message');
  r = await post(`api/frame/0/params`, JSON.stringify({ params: { rx: 'x' } }));
  check(r.status === 400 && (await r.json()).error.includes('params.rx'), 'a non-number parameter: 400 naming it');
  r = await post(`api/frame/99/status`, JSON.stringify({ status: 'accepted' }));
  check(r.status === 404, 'an unknown frame: 404');
  r = await post(`api/frame/${frameIndex(stem(corrupt))}/status`, JSON.stringify({ status: 'accepted' }));
  check(r.status === 422, 'a corrupt frame cannot be accepted');
  r = await post('api/train', JSON.stringify({ name: 'a/b' }));
  check(r.status === 400 && (await r.json()).error.includes('path characters'), 'API: a model name with "/" refused');
  // Issue 22: hostile requests are refused with a JSON error and the studio goes on.
  const host = new URL(studio.url).host, tok = { 'X-Facecap-Token': studio.token };
  r = await raw(studio.url, 'GET', '/%ff');
  check(r.status === 404 && JSON.parse(r.body).error.includes('no such page'), 'invalid UTF-8 in the URL: 404, no crash');
  r = await raw(studio.url, 'GET', '/api/frame/%ff%fe', tok);
  check(r.status === 404 && JSON.parse(r.body).error, 'invalid UTF-8 in an API path: 404, no crash');
  r = await raw(studio.url, 'GET', '/', { Host: 'evil.example:' + new URL(studio.url).port });
  check(r.status === 403 && !r.body.includes('facecap-token'), 'a foreign Host (DNS rebinding): 403, no page, no token');
  r = await raw(studio.url, 'POST', '/api/train', { 'Content-Type': 'text/plain', Origin: 'http://evil.example' }, '{"name":"csrf"}');
  check(r.status === 403, 'a cross-site text/plain POST /api/train: 403');
  r = await raw(studio.url, 'POST', '/api/train', { 'Content-Type': 'text/plain', ...tok }, '{"name":"csrf"}');
  check(r.status === 415, 'POST with text/plain even with the token: 415');
  r = await raw(studio.url, 'POST', '/api/save', { 'Content-Type': 'application/json', Origin: 'http://evil.example', ...tok }, '{}');
  check(r.status === 403, 'a foreign Origin with the token: 403');
  r = await raw(studio.url, 'GET', '/api/session', { Host: host });
  check(r.status === 403 && JSON.parse(r.body).error.includes('token'), 'an API call without the token: 403');
  check(!fs.existsSync(`${fit}/csrf.fcm`), 'no model written by the refused requests');
  const p = (await getJson('api/frame/0')).params;
  r = await post('api/frame/0/params', JSON.stringify({ params: { ...p, scale: 1e308 } }));
  check(r.status === 400 && (await r.json()).error.includes('params.scale'), 'scale 1e308: 400 naming it, not stored');
  r = await post('api/frame/0/params', JSON.stringify({ params: { ...p, rx: 400 } }));
  check(r.status === 400 && (await r.json()).error.includes('params.rx'), 'rx 400 degrees: 400');
  check(Math.abs((await getJson('api/frame/0')).params.scale - p.scale) < 1e-9, 'the refused parameters were not stored');
  check((await getJson('api/session')).frames.length === 7, 'the server still answers');
  check(pageErrors.length === 0, `no script errors in the page (${pageErrors.join('; ')})`);
  await stopStudio(studio);
  studio = null;

  // A second studio with the trained model: saved frames come back; the blank frame cannot be fitted.
  studio = await startStudio(['--sequence', seq, '--out', fit, '--model', `${fit}/tf_actor.fcm`]);
  const again = await getJson(`api/frame/${frameIndex(stem(fresh))}`);
  check(again.source === 'gsa' && again.targets.every((t, i) => Math.hypot(t.x - saved.targets[i].x, t.y - saved.targets[i].y) < 0.01),
    'round trip: the saved .gsa/.pts are read back (all points pinned where saved)');
  await page.goto(studio.url);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 60000 });
  await idle();
  await page.click(`#frames li:nth-child(${frameIndex('zz_blank') + 1})`);
  await idle();
  const blank = await page.textContent('#message');
  check(blank.includes('automatic first fit failed') && !(await page.isHidden('#message')), `blank frame: "${blank}"`);
  await shot('studio-unfitted.png');
  // Dragging the frame (not a point) moves the whole mesh.
  const blankIdx = frameIndex('zz_blank');
  const p0 = (await getJson(`api/frame/${blankIdx}`)).params;
  const cb = await page.locator('#canvas').boundingBox();
  await page.mouse.move(cb.x + 60, cb.y + 60);
  await page.mouse.down();
  await page.mouse.move(cb.x + 100, cb.y + 80, { steps: 8 });
  await page.mouse.up();
  await idle();
  const p1 = (await getJson(`api/frame/${blankIdx}`)).params;
  check(Math.abs(p1.tx - p0.tx - 40) <= 0.5 && Math.abs(p1.ty - p0.ty - 20) <= 0.5,
    `dragging the frame moved the mesh by (${(p1.tx - p0.tx).toFixed(1)}, ${(p1.ty - p0.ty).toFixed(1)}) px`);
  check((await getJson('api/session')).frames.length === 7, 'the server still answers');
  await stopStudio(studio);
  studio = null;
});
