// What the studio browser tests share (studio.test.mjs, take.test.mjs): outcome lines (PASS / FAIL: /
// SKIPPED:), the .pts reader, a studio process on a free port with its page's token, and headless chromium.
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';

export const CHROMIUM = '/usr/bin/chromium';

export function fail(msg) {
  console.log(`FAIL: ${msg}`);
  process.exit(1);
}
// Skips, or fails when FACECAP_REQUIRE_DATA=1 (CI: it must run).
export function skip(msg) {
  if (process.env.FACECAP_REQUIRE_DATA === '1') fail(`${msg} (FACECAP_REQUIRE_DATA=1: it must run)`);
  console.log(`SKIPPED: ${msg}`);
  process.exit(0);
}
export function check(cond, msg) {
  if (!cond) throw new Error(msg);
  console.log(`ok: ${msg}`);
}

export const stem = (i) => `franck_${String(i).padStart(5, '0')}`;
// The points of a .pts file, [[x, y], ...].
export const readPts = (file) => {
  const lines = fs.readFileSync(file, 'utf8').split('\n');
  const n = +lines[1].split(':')[1];
  return lines.slice(3, 3 + n).map((l) => l.trim().split(/\s+/).map(Number));
};

// playwright-core's chromium driver for Debian's chromium; skips when either is missing.
export function loadChromium() {
  if (!fs.existsSync(CHROMIUM)) skip(`${CHROMIUM} not found (Debian package chromium, toolchain/install-deps.sh)`);
  try {
    return createRequire(import.meta.url)('playwright-core').chromium;
  } catch (e) {
    skip(`playwright-core not installed (run npm ci in ${path.dirname(new URL(import.meta.url).pathname)})`);
  }
  return null;
}

// A fresh profile (--user-data-dir) per run: playwright passes it for a persistent context.
export function launchBrowser(chromium, work, viewport) {
  return chromium.launchPersistentContext(fs.mkdtempSync(path.join(work, 'chromium-')), {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport,
    deviceScaleFactor: 1,
  });
}

// `facecap studio --port 0 ARGS...`: its URL and the per-run token the page embeds (every API call needs it).
export async function startStudio(bin, args) {
  const child = spawn(bin, ['studio', '--port', '0', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  child.stderr.on('data', (d) => { err += d; });
  const url = await new Promise((ok, ko) => {
    let out = '';
    const t = setTimeout(() => ko(new Error(`studio did not start: ${out} ${err}`)), 120000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m) clearTimeout(t), ok(m[1]);
    });
    child.on('exit', (code) => ko(new Error(`studio exited (${code}): ${out} ${err}`)));
  });
  const html = await (await fetch(url)).text();
  const m = html.match(/<meta name="facecap-token" content="([0-9a-f]{32})">/);
  if (!m) throw new Error(`no token in the page: ${html.slice(0, 300)}`);
  return { child, url, token: m[1], stderr: () => err };
}

// SIGTERM; throws unless the studio exits 0.
export async function stopStudio(s) {
  const done = new Promise((ok) => s.child.on('exit', (code, sig) => ok({ code, sig })));
  s.child.kill('SIGTERM');
  const r = await done;
  if (r.code !== 0) throw new Error(`studio ended with ${r.code ?? r.sig}: ${s.stderr()}`);
}

// The points.yaml error per frame of `stems` in `folder` (its vertices.csv: a fit folder or a track output),
// by `facecap eval` against the ground truth of `seq`.
export function evalErrors(bin, work, seq, folder, stems) {
  fs.writeFileSync(`${work}/eval.list`, stems.join('\n') + '\n');
  try {
    execFileSync(bin, ['eval', '--sequence', seq, '--track', folder, '--list', `${work}/eval.list`, '--json', `${work}/eval.json`],
      { stdio: 'ignore' });
  } catch (e) { /* exit 1 when a frame has no fit: the JSON names it */ }
  return JSON.parse(fs.readFileSync(`${work}/eval.json`, 'utf8')).per_frame;
}

// What a test does with the page: the script errors it raised, waiting until its requests are answered, a key
// press, and screenshots into `shots` that never show the data's frames (the Talking Face terms forbid
// redistributing them: the frame image is hidden while the page is captured; wireframe, points and controls stay).
export function pageTools(page, shots) {
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  const idle = () => page.waitForFunction(() => document.body.dataset.busy === '0', null, { timeout: 300000 });
  const key = async (k) => { await page.keyboard.press(k); await idle(); };
  const shot = async (name, opts = {}) => {
    await page.evaluate(() => { document.getElementById('frame').style.visibility = 'hidden'; });
    await page.screenshot({ path: `${shots}/${name}`, ...opts });
    await page.evaluate(() => { document.getElementById('frame').style.visibility = ''; });
  };
  // Drags the named points of frame `index` onto their positions in `truth` (a .pts file's points) as a
  // person would: each from its handle by the offset between its target and the truth, in `steps` moves.
  const dragOnto = async (getJson, session, index, names, truth, steps) => {
    const all = session.points.map((p) => p.name);
    for (const name of names) {
      const i = all.indexOf(name);
      const t = (await getJson(`api/frame/${index}`)).targets[i];
      const b = await page.locator(`#handles circle[data-point="${name}"]`).boundingBox();
      const cx = b.x + b.width / 2, cy = b.y + b.height / 2;
      const goal = truth[session.points[i].landmark];
      await page.mouse.move(cx, cy);
      await page.mouse.down();
      await page.mouse.move(cx + goal[0] - t.x, cy + goal[1] - t.y, { steps });
      await page.mouse.up();
      await idle();
    }
  };
  return { errors, idle, key, shot, dragOnto };
}

// GET an API path of a running studio (with its token), as JSON.
export const apiGet = async (studio, u) => (await fetch(studio.url + u, { headers: { 'X-Facecap-Token': studio.token } })).json();

// Runs a test's body: PASS when it returns, FAIL: with the reason (and the studio's stderr) when it throws; the
// studio `current()` gives is stopped and the browser closed either way.
export async function outcome(browser, current, body) {
  try {
    await body();
    console.log('PASS');
  } catch (e) {
    console.log(`FAIL: ${e.message}`);
    if (current()) console.log(`studio stderr: ${current().stderr()}`);
    process.exitCode = 1;
  } finally {
    if (current()) current().child.kill('SIGTERM');
    await browser.close();
  }
}
