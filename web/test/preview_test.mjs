// The preview page in a real browser (Debian's chromium, headless, driven by playwright-core): it loads
// with no console error, a path request drawn on its floor streams every frame and plays to the end, the
// positions it decodes match the C++ client's (essgraph-client synth, OBJ frames) within the quantisation
// bound, and the rendered picture shows the character. Writes a screenshot and a JSON summary with the
// measurements (time from "go" to the first frame drawn, frames dropped in playback, bytes per frame).
//
//   node preview_test.mjs --url http://127.0.0.1:PORT/ --path PATH.json --out DIR
//                         [--client essgraph-client --server HOST:PORT] [--chromium /usr/bin/chromium]
// PATH.json: {"points": [[x, z], ...], "labels": ["", "walk", ...]} (labels[i]: the stretch ending at i).
// With --client, essgraph-client asks --server for the same request (web/src/path.js writes it as the
// README's path file) and its OBJ frames are the reference.
// Exit 0 when every check passed, 1 otherwise (each failure printed).
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { chromium } from 'playwright-core';
import { pathConstraint, pathFileJson } from '../src/path.js';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => {
  if (a.startsWith('--')) acc.push([a.slice(2), all[i + 1]?.startsWith('--') ? 'true' : all[i + 1]]);
  return acc;
}, []));
const out = args.out ?? '.';
fs.mkdirSync(out, { recursive: true });
const failures = [];
const check = (ok, what) => { console.log(`${ok ? 'ok' : 'FAIL'}: ${what}`); if (!ok) failures.push(what); };

function objVertices(file) {
  const v = [];
  for (const line of fs.readFileSync(file, 'utf8').split('\n'))
    if (line.startsWith('v ')) v.push(...line.slice(2).trim().split(/\s+/).map(Number));
  return v;
}

const request = JSON.parse(fs.readFileSync(args.path, 'utf8'));
if (args.client) {
  const file = path.join(out, 'constraint.json');
  fs.writeFileSync(file, pathFileJson(pathConstraint(request.points, request.labels)));
  args.expected = path.join(out, 'cpp-client');
  fs.rmSync(args.expected, { recursive: true, force: true });
  execFileSync(args.client, ['--server', args.server, 'synth', '--dataset', 'builtin', '--path', file, '--out', args.expected],
               { stdio: ['ignore', 'ignore', 'inherit'] });
  const glbDir = path.join(out, 'cpp-client-glb');
  fs.rmSync(glbDir, { recursive: true, force: true });
  execFileSync(args.client, ['--server', args.server, 'synth', '--dataset', 'builtin', '--path', file, '--out', glbDir,
                             '--format', 'glb'], { stdio: ['ignore', 'ignore', 'inherit'] });
  args.glb = path.join(glbDir, 'clip.glb');
}
const browser = await chromium.launch({
  executablePath: args.chromium ?? '/usr/bin/chromium',
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
const summary = {};
try {
  const page = await browser.newPage({ viewport: { width: Number(args.width ?? 1280), height: Number(args.height ?? 720) } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(args.url, { waitUntil: 'load' });
  await page.evaluate(() => window.essgraph.ready);
  await page.evaluate((r) => window.essgraph.setPath(r.points, r.labels), request);
  await page.click('#go');  // as a user would
  await page.waitForFunction(() => ['done', 'failed'].includes(window.essgraph.summary().status), null,
                             { timeout: 120000 });
  let s = await page.evaluate(() => window.essgraph.summary());
  check(s.status === 'done', `the stream ended OK (${s.status}${s.error ? ': ' + s.error : ''})`);
  check(s.complete && s.frames === s.planned && s.frames > 0, `every frame arrived (${s.frames} of ${s.planned})`);
  // Mid-playback: a screenshot with the character in it.
  await page.waitForFunction(() => window.essgraph.summary().shown >= window.essgraph.summary().frames / 2, null,
                             { timeout: 60000 });
  await page.screenshot({ path: path.join(out, 'preview.png') });
  const withMesh = await page.evaluate(() => window.essgraph.pixels());
  const without = await page.evaluate(() => window.essgraph.pixels({ hideMesh: true }));
  const differing = withMesh.cells.filter((v, i) => Math.abs(v - without.cells[i]) > 8).length;
  check(differing >= 20, `the character is in the picture (${differing} of ${withMesh.cells.length} cells differ from the scene without it)`);
  // Playback to the end at the stream's frame rate.
  await page.waitForFunction(() => window.essgraph.summary().shown === window.essgraph.summary().frames - 1, null,
                             { timeout: 120000 });
  s = await page.evaluate(() => window.essgraph.summary());
  summary.frames = s.frames;
  summary.ttff_ms = s.ttffMs;
  summary.header_ms = s.headerMs;
  summary.first_frame_arrived_ms = s.firstFrameMs;
  summary.render_ms = s.renderMs;
  summary.dropped_frames = s.dropped;
  summary.bytes_per_frame = s.bytes / s.frames;
  summary.path_error_mean_m = s.pathErrorMeanM;
  summary.cells_differing = differing;
  // Dropped frames and the time to the first frame are measurements (BENCHMARKS.md "Preview page"), not
  // checks: they depend on how busy the machine is. They are printed and written to preview.json.
  console.log(`measured: first frame drawn ${s.ttffMs.toFixed(0)} ms after "go", ${s.dropped} of ${s.frames} frames dropped at ${s.fps} fps`);
  if (args.expected) {
    const step = await page.evaluate(() => window.essgraph.state.header.gridStepM);
    const bound = step > 0 ? step : 1e-3;  // as tests/e2e/process_test.cpp holds the C++ client
    let worst = 0, compared = 0;
    for (const i of [0, Math.floor(s.frames / 2), s.frames - 1]) {
      const want = objVertices(path.join(args.expected, `frame_${String(i).padStart(5, '0')}.obj`));
      const got = await page.evaluate((k) => window.essgraph.positions(k), i);
      check(want.length === got.length, `frame ${i}: ${got.length / 3} vertices, the C++ client has ${want.length / 3}`);
      for (let k = 0; k < want.length; ++k) worst = Math.max(worst, Math.abs(want[k] - got[k]));
      compared += 1;
    }
    summary.max_position_difference_m = worst;
    check(compared === 3 && worst <= bound,
          `positions equal the C++ client's within the grid step (max ${worst.toExponential(2)} m, bound ${bound.toExponential(2)} m)`);
  }
  if (args.glb) {  // the same clip as a .glb file, opened in the page as a user would (the file picker)
    await page.setInputFiles('#glb', args.glb);
    await page.waitForFunction(() => window.essgraph.state.glbInfo || window.essgraph.state.error, null, { timeout: 60000 });
    const g = await page.evaluate(() => window.essgraph.state.glbInfo);
    check(g && g.meshes === s.frames && g.animations === 1 && Math.abs(g.duration - s.frames / s.fps) < 1e-3,
          `the .glb opens in the page: ${JSON.stringify(g)} (${s.frames} frames at ${s.fps} fps)`);
    await page.waitForTimeout(500);
    await page.screenshot({ path: path.join(out, 'preview-glb.png') });
  }
  summary.console_errors = errors;
  check(errors.length === 0, `no console error (${errors.join(' | ')})`);
} finally {
  await browser.close();
}
fs.writeFileSync(path.join(out, 'preview.json'), JSON.stringify(summary, null, 2) + '\n');
console.log(JSON.stringify(summary));
process.exit(failures.length ? 1 : 0);
