// The browser viewer (cli/viewer, docs/service.md) in a real browser: Debian's chromium, headless,
// driven by puppeteer-core (no browser download). It opens the viewer of `pbvr serve --http`,
// drags to orbit, drags an opacity point, waits until the progressive image has converged, takes
// a screenshot of the image, and compares it with `pbvr render` of the same camera and transfer
// function (`pbvr compare`): the eq. 17 error E must be within the frame's own noise (its
// estimated error, from the per-pixel variance over the passes).
//
// Usage: node viewer_test.mjs PBVR SOURCE_DIR NODE_MODULES_DIR
import { spawn, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import readline from 'node:readline';

const [pbvr, source, modules] = process.argv.slice(2);
const require = createRequire(path.join(path.resolve(modules), 'index.js'));
const puppeteer = require('puppeteer-core');
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'pbvr-viewer-'));
let server = null, browser = null, failed = false;
const fail = (what) => { console.log('FAIL: ' + what); failed = true; };

try {
  execFileSync('/usr/bin/python3', [path.join(source, 'scripts/make-test-mesh.py'), path.join(tmp, 'blobs.vtu'), '12']);
  const scene = JSON.parse(fs.readFileSync(path.join(source, 'scenes/generated_blobs.json'), 'utf8'));
  scene.mesh = 'blobs.vtu';
  scene.image.width = scene.image.height = 192;
  scene.render.passes = 64;
  fs.writeFileSync(path.join(tmp, 'scene.json'), JSON.stringify(scene));

  server = spawn(pbvr, ['serve', path.join(tmp, 'scene.json'), '--http', '127.0.0.1:0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const url = await new Promise((ok, no) => {
    readline.createInterface({ input: server.stdout }).once('line', (l) => ok(JSON.parse(l).url));
    server.once('exit', (c) => no(new Error('pbvr serve exited ' + c)));
  });

  browser = await puppeteer.launch({
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--force-color-profile=srgb', '--no-first-run'],
  });
  const page = await browser.newPage();
  await page.setViewport({ width: 1000, height: 700, deviceScaleFactor: 1 });
  page.on('console', (m) => console.log('page:', m.text()));
  await page.goto(url);
  const converged = async (after) => page.waitForFunction(
    (n) => window.pbvr && window.pbvr.converged && window.pbvr.finalRequest === window.pbvr.requests && window.pbvr.requests > n,
    { timeout: 120000 }, after);
  await converged(0);
  const before = await page.evaluate(() => JSON.stringify(window.pbvr.camera));

  // Orbit: drag across the image.
  const box = await (await page.$('#image')).boundingBox();
  let n = await page.evaluate(() => window.pbvr.requests);
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 60, box.y + box.height / 2 + 25, { steps: 6 });
  await page.mouse.up();
  await converged(n);
  const after = await page.evaluate(() => JSON.stringify(window.pbvr.camera));
  if (after === before) fail('the drag did not move the camera');

  // Edit an opacity point: drag point 1 (an inner one) up.
  n = await page.evaluate(() => window.pbvr.requests);
  const pointsBefore = await page.evaluate(() => window.pbvr.tf.Points.slice());
  const [px, py] = await page.evaluate(() => window.pbvr.pointOnScreen(1));
  await page.mouse.move(px, py);
  await page.mouse.down();
  await page.mouse.move(px + 3, py - 40, { steps: 4 });
  await page.mouse.up();
  await converged(n);
  const state = await page.evaluate(() => ({ req: window.pbvr.lastRequest, final: window.pbvr.final,
                                              frames: window.pbvr.frames, requests: window.pbvr.requests }));
  if (state.req.transfer_function.Points[5] <= pointsBefore[5]) fail('the opacity point did not rise');
  console.log(`viewer: ${state.requests} requests, ${state.frames} images shown (running averages and finals); ` +
              `final ${state.final.passes} passes, estimated E ${state.final.estimated_error.toFixed(3)}`);
  if (state.frames <= state.requests) console.log('note: no running average was shown before a final image');

  const shot = path.join(tmp, 'viewer.png');
  await (await page.$('#image')).screenshot({ path: shot });

  // The same frame from the command line.
  const again = JSON.parse(JSON.stringify(scene));
  again.camera = state.req.camera;
  again.transfer_function = state.req.transfer_function;
  Object.assign(again.render, state.req.render);
  fs.writeFileSync(path.join(tmp, 'again.json'), JSON.stringify(again));
  const ref = path.join(tmp, 'render.png');
  execFileSync(pbvr, ['render', path.join(tmp, 'again.json'), '-o', ref], { stdio: ['ignore', 'ignore', 'inherit'] });
  const out = execFileSync(pbvr, ['compare', shot, ref]).toString();
  const e = parseFloat(out.split(/\s+/)[1]);
  console.log(`screenshot vs pbvr render: ${out.trim()} (noise: estimated E ${state.final.estimated_error.toFixed(3)})`);
  if (!(e <= state.final.estimated_error)) fail(`E ${e} of the screenshot against pbvr render exceeds the frame's noise`);
} catch (err) {
  fail(String(err && err.stack || err));
} finally {
  if (browser) await browser.close();
  if (server) {
    server.kill('SIGTERM');
    const code = await new Promise((ok) => server.exitCode !== null ? ok(server.exitCode) : server.once('exit', ok));
    if (code !== 0) fail('pbvr serve exit ' + code + ' after SIGTERM');
  }
  fs.rmSync(tmp, { recursive: true, force: true });
}
console.log(failed ? 'viewer test failed' : 'viewer test passed');
process.exit(failed ? 1 : 0);
