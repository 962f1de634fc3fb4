// Headless Chromium test of `facecap studio --track` (issue 21 item 8, the post-editing of thesis 5.2): a take
// of Talking Face frames 300-323 tracked by `facecap track` with the generic IMM bundle (a model of other
// people, so every frame is tracked worse than 0.05 of the error measure); the actor's training fits are
// `facecap adapt`'s of frames 0:500:50. The page opens the take, scrubs it, goes to the worst frame, the
// person drags its points onto the ground truth, adds it to the training set and retrains.
// Usage: node take.test.mjs FACECAP_BIN WORKDIR GENERIC_MODEL   (env FACECAP_DATA). Prints PASS, FAIL: or SKIPPED:.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { apiGet, check, evalErrors, fail, outcome, launchBrowser, loadChromium, readPts, pageTools, skip, startStudio, stem, stopStudio } from './harness.mjs';

const [bin, work, generic] = process.argv.slice(2);
const data = process.env.FACECAP_DATA;

if (!bin || !work) fail('usage: take.test.mjs FACECAP_BIN WORKDIR GENERIC_MODEL');
if (!data || !fs.existsSync(path.join(data, 'talking_face/images'))) skip(`${data}/talking_face not found`);
if (!generic || !fs.existsSync(generic)) skip(`generic model '${generic}' not built (target generic_model)`);
const chromium = loadChromium();

const t0 = Date.now();
const tf = path.join(data, 'talking_face');
const run = (args) => execFileSync(bin, args, { stdio: ['ignore', 'pipe', 'pipe'] }).toString();

fs.rmSync(work, { recursive: true, force: true });
const take = path.join(work, 'take'), fit = path.join(work, 'fit'), trk = path.join(work, 'trk');
for (const d of [`${take}/images`, `${take}/points`]) fs.mkdirSync(d, { recursive: true });
const first = 300, count = 24;
for (let i = first; i < first + count; ++i) {
  fs.symlinkSync(`${tf}/images/${stem(i)}.jpg`, `${take}/images/${stem(i)}.jpg`);
  fs.symlinkSync(`${tf}/points/${stem(i)}.pts`, `${take}/points/${stem(i)}.pts`);
}
run(['adapt', '--sequence', tf, '--frames', '0:500:50', '--out', fit, '--no-overlays']);
run(['track', '--sequence', take, '--model', generic, '--out', trk, '--init', 'landmarks']);

const errors = (folder, stems) => evalErrors(bin, work, take, folder, stems);
// Screenshots for docs/ with FACECAP_STUDIO_SCREENSHOTS=DIR (without the frame image: harness.mjs pageTools).
const shots = process.env.FACECAP_STUDIO_SCREENSHOTS || path.join(work, 'screenshots');
fs.mkdirSync(shots, { recursive: true });
const browser = await launchBrowser(chromium, work, { width: 1200, height: 1000 });
let studio = null;
await outcome(browser, () => studio, async () => {
  const page = browser.pages()[0] || (await browser.newPage());
  const { errors: pageErrors, idle, key, shot, dragOnto } = pageTools(page, shots);
  const getJson = (u) => apiGet(studio, u);
  const label = () => page.textContent('#take-label');

  studio = await startStudio(bin, ['--track', trk, '--sequence', take, '--model', generic, '--out', fit, '--training', tf]);
  await page.goto(studio.url);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 60000 });
  await idle();
  const session = await getJson('api/session');
  const names = session.points.map((p) => p.name);
  check(session.mode === 'take' && session.frames.length === count, `the take's ${count} frames are open`);
  check(!(await page.isHidden('#take')), 'the take timeline is shown');
  check(await page.locator('#bars rect').count() === count, `a timeline bar per frame (${count})`);
  const tracked = await page.locator('#bars rect.tracking').count();
  check(tracked === count, `every bar coloured as tracking (${tracked})`);
  check((await label()).startsWith(`1 / ${count}: ${stem(first)}`), `frame 1 shown: "${await label()}"`);
  check((await page.getAttribute('#mesh', 'd')).split('M').length > 200, 'the tracked mesh is drawn');

  // Scrubbing: the arrow keys, then the slider.
  for (let k = 0; k < 3; ++k) await key('ArrowRight');
  check((await label()).startsWith(`4 / ${count}: ${stem(first + 3)}`), `ArrowRight x3: "${await label()}"`);
  await key('ArrowLeft');
  check((await label()).startsWith(`3 / ${count}`), 'ArrowLeft: back one frame');
  await page.evaluate(() => {
    const s = document.getElementById('scrub');
    s.value = 17;
    s.dispatchEvent(new Event('input'));
  });
  await idle();
  check((await label()).startsWith(`18 / ${count}: ${stem(first + 17)}`), `the slider scrubbed to frame 18: "${await label()}"`);
  check(+(await page.getAttribute('#cursor', 'x1')) === 17.5, 'the timeline cursor follows');
  const f17 = await getJson('api/frame/17');
  check(f17.source === 'track' && f17.track.state === 'tracking', `frame 18 starts from its tracked parameters (${f17.message})`);

  // The worst frame: w goes to the highest relative residual.
  const t = await getJson('api/take');
  const worst = t.worst[0], worstStem = t.frames[worst].stem;
  const rels = t.frames.map((f) => f.relative);
  check(rels[worst] === Math.max(...rels), `the worst frame is ${worstStem} (quality ${rels[worst].toFixed(2)}, median ${rels.slice().sort((a, b) => a - b)[12].toFixed(2)})`);
  await key('w');
  check((await label()).includes(worstStem), `w shows the worst frame: "${await label()}"`);
  await key('w');
  check((await label()).includes(t.frames[t.worst[1]].stem), 'w again: the second worst');
  await page.click(`#bars rect[data-index="${worst}"]`);
  await idle();
  check((await label()).includes(worstStem), 'a click on its bar goes back to it');
  await shot('studio-take.png');
  const before = errors(trk, [worstStem])[worstStem];
  check(before > 0.05, `as tracked by the generic model, ${worstStem} has the error ${before.toFixed(4)}`);

  // The person corrects it: drags eight points onto their ground-truth positions.
  const truth = readPts(`${take}/points/${worstStem}.pts`);
  const moves = ['right_eye_outer', 'left_eye_outer', 'right_eye_inner', 'left_eye_inner', 'right_mouth_corner',
    'left_mouth_corner', 'nose_tip', 'chin'];
  await dragOnto(getJson, session, worst, moves, truth, 8);
  const corrected = await getJson(`api/frame/${worst}`);
  check(corrected.targets.filter((x) => x.pinned).length === moves.length, `${moves.length} points pinned`);
  check(!corrected.added, 'not in the training set before it is added');

  // Add it to the training set (t): its fit, points and image are saved into the fit folder.
  await key('t');
  check((await label()).includes('in the training set'), `added: "${await label()}"`);
  check(await page.locator(`#added-marks rect[data-index="${worst}"]`).count() === 1, 'the timeline marks it');
  await shot('studio-take-added.png');
  check(fs.existsSync(`${fit}/${worstStem}.gsa`) && fs.existsSync(`${fit}/take/${worstStem}.pgm`),
    `${worstStem}.gsa and take/${worstStem}.pgm in the fit folder`);
  const pts = readPts(`${fit}/${worstStem}.pts`);
  for (const name of moves) {
    const lm = session.points[names.indexOf(name)].landmark;
    check(Math.hypot(pts[lm][0] - truth[lm][0], pts[lm][1] - truth[lm][1]) < 0.05, `.pts: ${name} where it was dragged`);
  }
  const accepted = fs.readFileSync(`${fit}/accepted.txt`, 'utf8').trim().split('\n');
  check(accepted.length === 11 && accepted.at(-1) === worstStem, `accepted.txt: the 10 training frames and ${worstStem}`);
  const after = errors(fit, [worstStem])[worstStem];
  check(after < 0.6 * before && after < 0.035, `the correction lowered the error of ${worstStem}: ${before.toFixed(4)} -> ${after.toFixed(4)}`);

  // Retrain: the Train button trains on the 11 frames; the new bundle has the added frame.
  await page.fill('#model-name', 'tf_take');
  await page.click('#train');
  await page.waitForFunction(() => /: (done|failed)/.test(document.getElementById('train-state').textContent), null,
    { timeout: 600000 });
  const state = await page.textContent('#train-state');
  check(state.includes('done') && state.includes('on 11 frames') && state.includes('11 images'), `training: ${state}`);
  check(fs.existsSync(`${fit}/tf_take.fcm`), 'the bundle was written into the fit folder');
  check(/view \+0: 11 images/.test(fs.readFileSync(`${fit}/train.log`, 'utf8')), 'train.log: view +0 trained on 11 images');
  const rows = await page.locator('#residuals tr').allTextContents();
  check(rows.length === 2 && rows[1].startsWith(worstStem), `the added frame's residual in the new model: ${rows[1]}`);
  const status = await getJson('api/train');
  check(status.frames.includes(worstStem) && status.frames.length === 11, 'trained on the training frames and the added one');
  check(pageErrors.length === 0, `no script errors in the page (${pageErrors.join('; ')})`);
  await stopStudio(studio);
  studio = null;
  console.log(`ok: ${((Date.now() - t0) / 1000).toFixed(1)} s`);
});
