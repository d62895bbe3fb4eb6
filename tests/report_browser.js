#!/usr/bin/env node
// The batch report in a real browser: Debian's Chromium, headless, driven by playwright-core
// (lib/report/web/package.json, installed by the build), opens the report from disk (file://)
// and checks it as a person would find it:
//   - no console error and no page error on index.html and on every page it links to;
//   - every link, image, script and style sheet resolves to an existing file, and nothing is
//     asked of the network;
//   - every photo, accepted object and failure of summary.json appears (index and photo pages);
//   - every 3D viewer is drawn: a screenshot of each canvas has pixels other than its background;
//   - each page opens (load, and every viewer drawn) in less than MAX_OPEN_MS, the browser
//     running already (its GPU process started).
// Usage: report_browser.js NODE_MODULES REPORT_DIR SUMMARY_JSON [SCREENSHOT_PNG]
// Prints one line per page and check; exits 1 when any check failed, 2 when it could not run.
'use strict';
const fs = require('fs');
const path = require('path');
const url = require('url');

const MAX_OPEN_MS = 2000;
const OPEN_TRIES = 3;
const [nodeModules, reportDir, summaryFile, screenshotFile] = process.argv.slice(2);
if (!summaryFile) {
  console.error('usage: report_browser.js NODE_MODULES REPORT_DIR SUMMARY_JSON [SCREENSHOT_PNG]');
  process.exit(2);
}
const {chromium} = require(path.resolve(nodeModules, 'playwright-core'));
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
const failures = [];
const fail = (message) => { failures.push(message); console.log('FAILED: ' + message); };

// Where a reference of a page leads on disk, or null for what is not a file.
function fileOf(href) {
  const u = new URL(href);
  if (u.protocol === 'data:') return null;
  if (u.protocol !== 'file:') return undefined;
  u.hash = '';
  u.search = '';
  return url.fileURLToPath(u);
}

// The share of a screenshot's pixels that differ from its background, the PNG decoded by the
// browser: a viewer drawn shows its mesh over the clear colour.
async function drawnPixels(context, png) {
  const page = await context.newPage();
  const share = await page.evaluate(async (data) => {
    const image = new Image();
    image.src = 'data:image/png;base64,' + data;
    await image.decode();
    const canvas = document.createElement('canvas');
    canvas.width = image.width;
    canvas.height = image.height;
    const context2d = canvas.getContext('2d');
    context2d.drawImage(image, 0, 0);
    const p = context2d.getImageData(0, 0, image.width, image.height).data;
    // The background: the most frequent colour.
    const counts = new Map();
    for (let i = 0; i < p.length; i += 4) {
      const key = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
      counts.set(key, (counts.get(key) || 0) + 1);
    }
    const background = [...counts.entries()].reduce((a, b) => (b[1] > a[1] ? b : a))[0];
    const [r, g, b] = [background >> 16, (background >> 8) & 255, background & 255];
    let other = 0;
    for (let i = 0; i < p.length; i += 4)
      if (Math.abs(p[i] - r) + Math.abs(p[i + 1] - g) + Math.abs(p[i + 2] - b) > 30) other++;
    return other / (p.length / 4);
  }, png.toString('base64'));
  await page.close();
  return share;
}

// Opens a page and waits for its viewers; the time is the page's own (see the caller).
async function open(page, file) {
  await page.goto(url.pathToFileURL(file).href, {waitUntil: 'load'});
  const viewers = await page.locator('canvas.viewer').count();
  try {
    const handle = await page.waitForFunction(() => {
      const load = performance.getEntriesByType('navigation')[0].loadEventEnd;
      const drawn = [...document.querySelectorAll('canvas.viewer')].map((c) => Number(c.dataset.drawn));
      return load > 0 && drawn.every((t) => t > 0) && Math.max(load, ...drawn);
    }, null, {timeout: 10000});
    return {viewers, drawn: true, openMs: Math.round(await handle.jsonValue())};
  } catch (e) {
    return {viewers, drawn: false, openMs: 0};
  }
}

async function main() {
  const summary = JSON.parse(fs.readFileSync(summaryFile, 'utf8'));
  const root = path.resolve(reportDir);
  const browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    // WebGL without a GPU: ANGLE on SwiftShader. The rest keeps Chromium off the network.
    args: ['--no-sandbox', '--use-angle=swiftshader-webgl', '--enable-unsafe-swiftshader',
           '--ignore-gpu-blocklist', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--disable-quic', '--no-first-run'],
  });
  const context = await browser.newContext({viewport: {width: 1280, height: 900}});
  // Nothing may come from the network (the machine has none: a request would only fail).
  context.on('request', (request) => {
    const where = request.url();
    if (!where.startsWith('file:') && !where.startsWith('data:')) fail('network request ' + where);
  });

  // Chromium starts its GPU process (here SwiftShader) at the first WebGL context: a browser
  // that runs already has it, so it is started before the pages are timed.
  const warmUp = await context.newPage();
  await warmUp.setContent('<canvas></canvas>');
  await warmUp.evaluate(() => document.querySelector('canvas').getContext('webgl2').finish());
  await warmUp.close();

  const toVisit = [path.join(root, 'index.html')];
  const visited = new Set();
  const pages = {};  // report-relative page -> {document facts}
  let screenshotSaved = false;
  while (toVisit.length) {
    const file = toVisit.shift();
    if (visited.has(file)) continue;
    visited.add(file);
    const name = path.relative(root, file);
    // Opened: from the navigation's start to the load event and every viewer drawn, by the
    // page's own clock (what a person waits for, without the driver's round trips); the best
    // of up to OPEN_TRIES openings, as the machine may be busy with other tests.
    let page, errors, viewers, drawn, openMs, tries = [];
    do {
      if (page) await page.close();
      page = await context.newPage();
      errors = [];
      page.on('console', (m) => { if (m.type() === 'error') errors.push('console: ' + m.text()); });
      page.on('pageerror', (e) => errors.push('page error: ' + e.message));
      page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
      ({viewers, drawn, openMs} = await open(page, file));
      tries.push(openMs);
    } while (drawn && openMs >= MAX_OPEN_MS && tries.length < OPEN_TRIES);
    openMs = Math.min(...tries);
    console.log(`${name}: opened in ${openMs} ms${tries.length > 1 ? ' (best of ' + tries.join(', ') + ')' : ''}, ` +
                `${viewers} viewer(s)${drawn ? '' : ' NOT drawn'}`);
    if (!drawn) fail(`${name}: viewers not drawn within 10 s`);
    if (openMs >= MAX_OPEN_MS) fail(`${name}: opened in ${openMs} ms, not under ${MAX_OPEN_MS} ms`);
    for (let i = 0; i < viewers; i++) {
      const canvas = page.locator('canvas.viewer').nth(i);
      await canvas.scrollIntoViewIfNeeded();
      const box = await canvas.boundingBox();  // inside its border
      const png = await page.screenshot(
          {clip: {x: box.x + 2, y: box.y + 2, width: box.width - 4, height: box.height - 4}});
      const share = await drawnPixels(context, png);
      const mesh = await canvas.getAttribute('data-mesh');
      if (share < 0.005) fail(`${name}: viewer of ${mesh}: ${(100 * share).toFixed(2)}% of its pixels drawn`);
      if (screenshotFile && !screenshotSaved) {
        fs.writeFileSync(screenshotFile, png);
        screenshotSaved = true;
        console.log(`${name}: viewer of ${mesh} (${(100 * share).toFixed(1)}% drawn) in ${screenshotFile}`);
      }
    }
    // SVG links included (their href is no string: resolved here).
    const references = await page.evaluate(() => [
      ...[...document.querySelectorAll('a[href], link[href]')].map((e) => e.getAttribute('href')),
      ...[...document.querySelectorAll('img[src], script[src]')].map((e) => e.getAttribute('src'))]
      .map((ref) => new URL(ref, document.baseURI).href));
    for (const ref of references) {
      const target = fileOf(ref);
      if (target === null) continue;
      if (target === undefined) { fail(`${name}: links outside the disk: ${ref}`); continue; }
      if (!fs.existsSync(target)) { fail(`${name}: ${ref}: no such file`); continue; }
      if (target.endsWith('.html') && target.startsWith(root + path.sep)) toVisit.push(target);
    }
    pages[name] = await page.evaluate(() => ({
      photos: [...document.querySelectorAll('tr[data-photo]')].map((e) => e.dataset.photo),
      objects: [...document.querySelectorAll('tr[data-object]')].map((e) => e.dataset.object),
      sections: [...document.querySelectorAll('section[data-object]')].map((e) => e.dataset.object),
      failed: [...document.querySelectorAll('tr[data-failed]')].map(
          (e) => [e.dataset.failed, e.innerText.replace(/\s+/g, ' ')]),
    }));
    for (const e of errors) fail(`${name}: ${e}`);
    await page.close();
  }

  // What summary.json lists, where a person would look for it.
  const index = pages['index.html'];
  for (const p of summary.per_photo) {
    if (!index.photos.includes(p.photo)) fail(`index.html: photo ${p.photo} missing`);
    const page = pages[path.join('photos', p.photo + '.html')];
    if (!page) { fail(`photos/${p.photo}.html: not linked from the index`); continue; }
    for (const o of p.objects) {
      if (!index.objects.includes(p.photo + '/' + o)) fail(`index.html: object ${p.photo}/${o} missing`);
      if (!page.sections.includes(o)) fail(`photos/${p.photo}.html: object ${o} missing`);
    }
  }
  if (index.photos.length !== summary.per_photo.length)
    fail(`index.html: ${index.photos.length} photos, summary.json has ${summary.per_photo.length}`);
  for (const f of summary.failed) {
    const row = index.failed.find(([stem]) => stem === f.photo);
    if (!row) fail(`index.html: failed photo ${f.photo} missing`);
    else if (!row[1].includes(f.error.replace(/\s+/g, ' ').trim()))
      fail(`index.html: the error of ${f.photo} is not shown whole`);
  }
  const objects = summary.per_photo.reduce((n, p) => n + p.objects.length, 0);
  console.log(`report_browser: ${visited.size} page(s), ${summary.per_photo.length} photo(s), ` +
              `${objects} object(s), ${summary.failed.length} failure(s); ${failures.length} failed check(s)`);
  await browser.close();
  return failures.length ? 1 : 0;
}

main().then((code) => process.exit(code), (e) => {
  console.error('report_browser: could not run: ' + (e && e.stack || e));
  process.exit(2);
});
