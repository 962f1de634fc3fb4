// Picture test of the SVG plots (eval --svg, plot --track): headless Debian chromium (playwright-core from
// tests/studio) renders each SVG; from the screenshot: the picture is not blank and every axis frame, tick label,
// title and legend is drawn inside the canvas; from the rendered layout: no two texts overlap.
// Usage: node plot_picture.test.mjs WORKDIR SVG... (FACECAP_PLOT_SCREENSHOTS=DIR keeps the PNGs there).
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';

const [work, ...svgs] = process.argv.slice(2);
const required = process.env.FACECAP_REQUIRE_DATA === '1';
const CHROMIUM = '/usr/bin/chromium';
const fail = (msg) => { console.log(`FAIL: ${msg}`); process.exit(1); };
const skip = (msg) => {
  if (required) fail(`${msg} (FACECAP_REQUIRE_DATA=1: it must run)`);
  console.log(`SKIPPED: ${msg}`);
  process.exit(0);
};
if (!work || svgs.length === 0) fail('usage: plot_picture.test.mjs WORKDIR SVG...');
if (!fs.existsSync(CHROMIUM)) skip(`${CHROMIUM} not found (Debian package chromium)`);
let chromium;
try {
  const studio = path.join(path.dirname(new URL(import.meta.url).pathname), '../studio/package.json');
  chromium = createRequire(studio)('playwright-core').chromium;
} catch (e) {
  skip('playwright-core not installed (toolchain/install-deps.sh runs npm ci in tests/studio)');
}
fs.mkdirSync(work, { recursive: true });
for (const svg of svgs) if (!fs.existsSync(svg)) fail(`${svg} was not written`);
const shots = process.env.FACECAP_PLOT_SCREENSHOTS || path.join(work, 'screenshots');
fs.mkdirSync(shots, { recursive: true });

const browser = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(work, 'chromium-')), {
  executablePath: CHROMIUM,
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync'],
  viewport: { width: 1000, height: 800 },
  deviceScaleFactor: 1,
});
try {
  const page = browser.pages()[0] || (await browser.newPage());
  for (const svg of svgs) {
    const name = path.basename(svg);
    await page.goto('file://' + path.resolve(svg));
    const size = await page.evaluate(() => {
      const s = document.documentElement;
      return { w: Math.ceil(s.width.baseVal.value), h: Math.ceil(s.height.baseVal.value) };
    });
    await page.setViewportSize({ width: size.w, height: size.h });
    const png = await page.screenshot({ fullPage: true, path: path.join(shots, name.replace(/\.svg$/, '.png')) });
    // The layout as rendered: every text's and plot frame's box.
    const boxes = await page.evaluate(() => [...document.querySelectorAll('text, rect.plot-area')].map((e) => {
      const r = e.getBoundingClientRect();
      return { kind: e.tagName, cls: e.getAttribute('class'), text: e.textContent, x: r.left, y: r.top, w: r.width, h: r.height };
    }));
    // The screenshot's pixels, decoded by the browser itself.
    const pixels = await page.evaluate(async ({ b64, boxes }) => {
      const img = new Image();
      img.src = 'data:image/png;base64,' + b64;
      await img.decode();
      const c = document.createElementNS('http://www.w3.org/1999/xhtml', 'canvas');
      c.width = img.width; c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      const dark = (x, y) => { const i = 4 * (y * c.width + x); return d[i] + d[i + 1] + d[i + 2] < 3 * 200; };
      let ink = 0; const colours = new Set();
      for (let i = 0; i < d.length; i += 4) {
        colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
        if (d[i] + d[i + 1] + d[i + 2] < 3 * 200) ink++;
      }
      // Ink inside each box (a label that is drawn), and the frames' left and bottom edges (the axes) dark.
      const inked = boxes.map((b) => {
        let n = 0;
        for (let y = Math.max(0, Math.floor(b.y)); y < Math.min(c.height, Math.ceil(b.y + b.h)); y++)
          for (let x = Math.max(0, Math.floor(b.x)); x < Math.min(c.width, Math.ceil(b.x + b.w)); x++) if (dark(x, y)) n++;
        return n;
      });
      const axes = boxes.map((b) => {
        if (b.kind !== 'rect') return true;
        const x = Math.round(b.x + 0.5), y = Math.round(b.y + b.h - 0.5);
        let left = 0, bottom = 0;
        for (let k = 0; k < b.h; k += 4) left += dark(x, Math.round(b.y + k)) || dark(x - 1, Math.round(b.y + k)) ? 1 : 0;
        for (let k = 0; k < b.w; k += 4) bottom += dark(Math.round(b.x + k), y) || dark(Math.round(b.x + k), y - 1) ? 1 : 0;
        return left >= 0.9 * Math.floor(b.h / 4) && bottom >= 0.9 * Math.floor(b.w / 4);
      });
      return { w: c.width, h: c.height, ink, colours: colours.size, inked, axes };
    }, { b64: png.toString('base64'), boxes });

    const where = (b) => `${b.kind}.${b.cls} '${b.text}' at ${b.x.toFixed(0)},${b.y.toFixed(0)} ${b.w.toFixed(0)}x${b.h.toFixed(0)}`;
    if (pixels.w !== size.w || pixels.h !== size.h) fail(`${name}: screenshot ${pixels.w}x${pixels.h}, canvas ${size.w}x${size.h}`);
    const share = pixels.ink / (pixels.w * pixels.h);
    if (share < 0.01 || pixels.colours < 4) fail(`${name}: blank picture (${(100 * share).toFixed(2)} % ink, ${pixels.colours} colours)`);
    const texts = boxes.filter((b) => b.kind === 'text');
    const frames = boxes.filter((b) => b.kind === 'rect');
    if (frames.length < 4) fail(`${name}: ${frames.length} plot frames`);
    for (const cls of ['plot-title', 'panel-title', 'tick', 'axis-label'])
      if (!texts.some((b) => b.cls === cls)) fail(`${name}: no ${cls} text`);
    boxes.forEach((b, i) => {
      if (b.x < 0 || b.y < 0 || b.x + b.w > size.w + 0.5 || b.y + b.h > size.h + 0.5) fail(`${name}: outside the canvas: ${where(b)}`);
      if (b.kind === 'text' && b.text.trim() && pixels.inked[i] < 3) fail(`${name}: not drawn in the screenshot: ${where(b)}`);
      if (!pixels.axes[i]) fail(`${name}: the axes of the frame ${where(b)} are not drawn`);
    });
    for (let i = 0; i < texts.length; i++)
      for (let j = i + 1; j < texts.length; j++) {
        const a = texts[i], b = texts[j];
        if (a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h)
          fail(`${name}: overlapping texts: ${where(a)} and ${where(b)}`);
      }
    // Tick labels, titles and legends never sit on a curve: none inside a plot frame.
    for (const t of texts)
      for (const f of frames)
        if (t.x < f.x + f.w - 1 && f.x + 1 < t.x + t.w && t.y < f.y + f.h - 1 && f.y + 1 < t.y + t.h)
          fail(`${name}: text inside a plot area: ${where(t)}`);
    console.log(`ok: ${name}: ${size.w}x${size.h}, ${frames.length} panels, ${texts.length} texts inside the canvas, ` +
      `none overlapping, ${(100 * share).toFixed(1)} % ink`);
  }
} finally {
  await browser.close();
}
console.log('PASS');
