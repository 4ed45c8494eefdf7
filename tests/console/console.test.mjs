// The operator console in a real browser (Debian's chromium, headless, driven by puppeteer-core)
// against the real affordd on loopback: every page, and the RPCs behind each action checked
// through affordctl. Exits 77 (skipped) only where chromium is missing or cannot start.
//
// Environment: AFFORDD, AFFORDCTL, NODE_MODULES (the console's npm packages), CHROMIUM,
// AFFORD_SHARED_DATA; CONSOLE_SCREENSHOTS=DIR also writes a screenshot of each page there.
import assert from 'node:assert/strict';
import {spawnSync} from 'node:child_process';
import {mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, statSync} from 'node:fs';
import {tmpdir} from 'node:os';
import {join, relative} from 'node:path';
import {after, before, test} from 'node:test';

import {ADMIN_TOKEN, ROBOT_TOKEN, scaled, startAffordd} from './affordd.mjs';

const {default: puppeteer} = await import(join(process.env.NODE_MODULES, 'puppeteer-core/lib/esm/puppeteer/puppeteer-core.js'));
const {unzipSync} = await import(join(process.env.NODE_MODULES, 'fflate/esm/index.mjs'));
const DATA = process.env.AFFORD_SHARED_DATA;
const POSECNN = join(DATA, 'scenes/posecnn');
const SHOTS = process.env.CONSOLE_SCREENSHOTS;

let browser;
try {
  browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader']});
} catch (error) {
  console.log(`SKIP: chromium cannot start here (${error.message.split('\n')[0]})`);
  process.exit(77);
}

let server;
let page;

// The console's JSON API as a client that is not a browser.
async function api(path, body, {token = ADMIN_TOKEN, headers = {}} = {}) {
  const response = await fetch(server.console + path.replace(/^\//, ''), {
    method: 'POST', body: JSON.stringify(body),
    headers: {'Content-Type': 'application/json', ...(token ? {Authorization: `Bearer ${token}`} : {}), ...headers}});
  return {status: response.status, body: await response.json()};
}

// A fresh load of the page (a hash change alone would keep the page as it was).
async function open(hash) {
  await page.goto('about:blank');
  await page.goto(server.console + hash);
  await page.waitForSelector('body[data-ready="true"]', {timeout: scaled(60000)});
}

async function shoot(name) {
  if (!SHOTS) return;
  mkdirSync(SHOTS, {recursive: true});
  await new Promise((resolve) => setTimeout(resolve, 1500));  // pose pictures and WebGL
  await page.screenshot({path: join(SHOTS, `console-${name}.png`)});
}

async function messageText() {
  await page.waitForSelector('#message:not([hidden])', {timeout: scaled(30000)});
  return page.$eval('#message', (e) => e.textContent);
}

before(async () => {
  // The shared YCB models only: the demo models are procedural look-alikes of them.
  server = await startAffordd(['--no-demo-models']);
  server.ctl(['model', 'add', join(DATA, 'meshes/ycb/manifest.csv'), '--wait']);
  server.ctl(['label', 'import', join(DATA, 'labels/affordances.json')]);
  page = await browser.newPage();
  page.setDefaultTimeout(scaled(30000));
  await page.setViewport({width: 1400, height: 1000});
  page.on('pageerror', (error) => console.log(`page error: ${error.message}`));
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

test('the API refuses callers without a token, robots writing, and other sites', async () => {
  const anonymous = await api('/api/ModelAdmin/ListModels', {}, {token: null});
  assert.equal(anonymous.status, 401);
  assert.equal(anonymous.body.code, 'UNAUTHENTICATED');
  assert.match(anonymous.body.message, /ListModels needs credentials/);
  const robot = await api('/api/ModelAdmin/LabelModel', {name: 'ycb_mug', labels: []}, {token: ROBOT_TOKEN});
  assert.equal(robot.status, 403);
  assert.match(robot.body.message, /needs the admin role/);
  assert.equal((await api('/api/ModelAdmin/ListModels', {}, {token: ROBOT_TOKEN})).status, 200);
  const typo = await api('/api/ModelAdmin/GetModel', {nam: 'mug'});
  assert.equal(typo.status, 400);
  assert.match(typo.body.message, /not a GetModelRequest in JSON: nam/);
  const stream = await api('/api/Perception/RecognizeStream', {});
  assert.equal(stream.status, 404);
  const replication = await api('/api/Replication/GetServerStatus', {});
  assert.equal(replication.status, 404);
  const foreign = await api('/api/ModelAdmin/ListModels', {}, {headers: {Origin: 'http://example.org'}});
  assert.equal(foreign.status, 403);
  assert.match(foreign.body.message, /another origin/);
  const plain = await fetch(server.console + 'api/ModelAdmin/DeleteModel', {
    method: 'POST', body: '{"name": "ycb_mug"}', headers: {'Content-Type': 'text/plain', Authorization: `Bearer ${ADMIN_TOKEN}`}});
  assert.equal(plain.status, 403);
  assert.equal(server.ctl(['model', 'show', 'ycb_mug']).name, 'ycb_mug');  // nothing was deleted
});

test('the model list asks for the token, then lists and searches', async () => {
  await open('#/models');
  assert.match(await messageText(), /UNAUTHENTICATED/);
  await page.type('#token', ADMIN_TOKEN);
  await page.click('#token-form button');
  await page.waitForSelector('tr[data-model="ycb_mug"]', {timeout: scaled(30000)});
  const all = await page.$$eval('#model-table tbody tr', (rows) => rows.length);
  assert.equal(all, server.ctl(['model', 'list']).models.length);
  await page.type('#model-search', 'can');
  const shown = await page.$$eval('#model-table tbody tr', (rows) => rows.map((r) => r.dataset.model));
  assert.deepEqual(shown.sort(), ['YcbMasterChefCan', 'YcbTomatoSoupCan']);
  await shoot('models');
});

test('a mesh added from the page is registered; a bad one is refused; delete removes it', async () => {
  const bowl = join(DATA, 'meshes/furniture/bowl/katorlegaz__bowl.obj');
  await open('#/models');
  await page.click('#add-form summary');
  await (await page.$('#add-file')).uploadFile(join(POSECNN, '000003-color.png'));
  await page.type('#add-name', 'not_a_mesh');
  // A PNG sent as an OBJ: the server's words, and nothing added.
  await page.evaluate(() => {
    const input = document.getElementById('add-file');
    const renamed = new File([input.files[0]], 'picture.obj');
    const files = new DataTransfer();
    files.items.add(renamed);
    input.files = files.files;
  });
  await page.click('#add-model');
  assert.match(await messageText(), /^INVALID_ARGUMENT: /);
  assert.equal(server.ctl(['model', 'list']).models.some((m) => m.name === 'not_a_mesh'), false);
  await open('#/models');
  await page.click('#add-form summary');
  await (await page.$('#add-file')).uploadFile(bowl);
  await page.type('#add-name', 'page_bowl');
  await page.type('#add-category', 'bowl');
  await page.type('#add-scale', '0.428212');
  await page.select('#add-up', '+Y');
  await page.click('#add-model');
  await page.waitForSelector('body[data-page="model"][data-ready="true"] #mesh-view', {timeout: scaled(120000)});
  assert.match(await messageText(), /^added page_bowl: \d+ stable poses$/);
  const added = server.ctl(['model', 'show', 'page_bowl']);
  assert.equal(added.category, 'bowl');
  assert.equal(added.up_axis, '+Y');
  assert.ok(Math.abs(added.bbox_max[1] - added.bbox_min[1] - 0.17) < 0.01, 'height 17 cm');
  page.once('dialog', (dialog) => dialog.accept());
  await page.click('#delete-model');
  await page.waitForSelector('body[data-page="models"][data-ready="true"]');
  assert.equal(await messageText(), 'deleted page_bowl');
  assert.equal(server.ctl(['model', 'list']).models.some((m) => m.name === 'page_bowl'), false);
});

test("the mug's page shows the mesh in 3D, its poses and their affordances", async () => {
  await open('#/model/ycb_mug');
  await page.waitForSelector('.pose[data-pose="2"] img[src^="data:image/png"]', {timeout: scaled(30000)});
  const poses = server.ctl(['model', 'show', 'ycb_mug']).stable_poses;
  assert.equal(await page.$$eval('.pose', (cards) => cards.length), Math.min(12, poses.length));
  // The 3D view drew the mesh: its canvas is not one colour.
  const colours = await page.$eval('#mesh-view', (canvas) => {
    const gl = canvas.getContext('webgl2');
    const pixels = new Uint8Array(4 * 64 * 64);
    gl.readPixels(canvas.width / 2 - 32, canvas.height / 2 - 32, 64, 64, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    return new Set(Array.from({length: 64 * 64}, (_, i) => pixels.slice(4 * i, 4 * i + 3).join(','))).size;
  });
  assert.ok(colours > 10, `the 3D view shows ${colours} colours`);
  await shoot('model');
});

test('labelling pose 2 containment available is one LabelModel call', async () => {
  await open('#/model/ycb_mug');
  await page.select('select[data-pose="2"][data-affordance="CONTAINMENT"]', 'available');
  await page.click('#save-labels');
  assert.match(await messageText(), /labelled 1 affordance/);
  const labels = server.ctl(['model', 'show', 'ycb_mug']).labels;
  assert.equal(labels.containment.per_pose[2], '1');
  const pose2 = server.ctl(['model', 'show', 'ycb_mug']).stable_poses[2].affordances.containment;
  assert.equal(pose2.source, 'label');
  assert.equal(pose2.state, 'available');
  // Cleared again from the page: pose 2's label was the only one, so none is left.
  await open('#/model/ycb_mug');
  await page.select('select[data-pose="2"][data-affordance="CONTAINMENT"]', 'clear');
  await page.click('#save-labels');
  assert.match(await messageText(), /labelled 1 affordance/);
  const mug = server.ctl(['model', 'show', 'ycb_mug']);
  assert.equal(mug.labels.containment, undefined);
  assert.notEqual(mug.stable_poses[2].affordances.containment.source, 'label');
  assert.ok(mug.labels.rollable, 'the other affordances keep their labels');
});

test('a bad rule tolerance gets the server\'s message and changes nothing', async () => {
  const before = server.ctl(['model', 'show', 'ycb_mug']).labels;
  await open('#/model/ycb_mug');
  await page.select('#rules-affordance', 'ROLLABLE');
  await page.click('#rules-form input[value="side"]');
  await page.$eval('#rules-tolerance', (input) => { input.value = '200'; });
  await page.click('#apply-rules');
  const message = await messageText();
  assert.match(message, /INVALID_ARGUMENT/);
  assert.match(message, /tolerance for rollable must be in \(0, 90\] degrees/);
  assert.deepEqual(server.ctl(['model', 'show', 'ycb_mug']).labels, before);
});

test('a retrain started on the page runs to its end, and its version is served', async () => {
  const versionsBefore = server.ctl(['classifiers', 'list']).versions.length;
  await open('#/classifiers');
  await page.click('#retrain');
  await page.waitForSelector('#job-status[data-state]', {timeout: scaled(300000)});
  assert.equal(await page.$eval('#job-status', (e) => e.dataset.state), 'SUCCEEDED');
  const versions = server.ctl(['classifiers', 'list']).versions;
  assert.equal(versions.length, versionsBefore + 1);
  await page.waitForSelector(`#versions-table tr[data-version="${versions[0].version}"]`, {timeout: scaled(30000)});
  await shoot('classifiers');
});

test('a real PoseCNN frame recognised on the page shows the bowl, compared across versions', async () => {
  server.ctl(['train', '--wait', '--seed', '7']);  // version 2 serves; compare with 1
  await open('#/recognize');
  await page.select('#compare-version', '1');
  await (await page.$('#depth-file')).uploadFile(join(POSECNN, '000003-depth.png'));
  await (await page.$('#colour-file')).uploadFile(join(POSECNN, '000003-color.png'));
  await page.select('#camera', 'posecnn');
  await page.click('#recognize');
  await page.waitForSelector('#objects-table', {timeout: scaled(120000)});
  const named = await page.$$eval('#objects-table > tbody > tr', (rows) => rows.map((r) => r.dataset.model));
  assert.ok(named.includes('ycb_bowl'), `named: ${named}`);
  // The bowl found resting in a stable pose (a second, partial match of it may have none).
  const bowl = await page.$$eval('#objects-table > tbody > tr[data-model="ycb_bowl"]', (rows) => rows
    .map((row) => ({pose: row.children[4].textContent,
                    compared: [...row.querySelectorAll('.compare[data-version="1"]')].map((e) => e.textContent)}))
    .find((b) => b.pose !== '-'));
  const byVersion1 = server.ctl(['model', 'show', 'ycb_bowl', '--classifier-version', '1'])
    .stable_poses[bowl.pose].affordances;
  assert.deepEqual(bowl.compared, ['rollable', 'containment', 'liquid-containment', 'unstable',
                                   'stackable-onto', 'sittable'].map((name) => {
    const v = byVersion1[name];
    return `version 1: ${v.state} ${v.source} ${v.confidence.toFixed(2)}`;
  }));
  assert.ok(await page.$('#overlay[src^="data:image/png"]'));
  await shoot('recognition');
  // A colour image given as the depth: the server's words on the page.
  await (await page.$('#depth-file')).uploadFile(join(POSECNN, '000003-color.png'));
  await page.click('#recognize');
  assert.equal(await messageText(),
               'INVALID_ARGUMENT: depth PNG has 3 channel(s) of 8 bits; expected one 16-bit channel');
});

test('an earlier classifier version is served again from the page', async () => {
  await open('#/classifiers');
  await page.click('#versions-table tr[data-version="1"] button.rollback');
  await page.waitForSelector('#versions-table tr[data-version="1"] b', {timeout: scaled(30000)});
  const versions = server.ctl(['classifiers', 'list']).versions;
  assert.deepEqual(versions.filter((v) => v.serving).map((v) => v.version), [1]);
  assert.equal(server.ctl(['model', 'show', 'ycb_bowl']).classifier_version, 1);
});

test('a model placed in the annotation view is refined by ICP onto its object', async () => {
  await open('#/annotate');
  await (await page.$('#annotate-depth')).uploadFile(join(POSECNN, '000003-depth.png'));
  await (await page.$('#annotate-colour')).uploadFile(join(POSECNN, '000003-color.png'));
  await page.select('#annotate-camera', 'posecnn');
  await page.select('#annotate-model', 'ycb_bowl');
  await page.click('#annotate-load');
  await page.waitForSelector('#annotate-cloud[data-points]', {timeout: scaled(60000)});
  const image = await (await page.$('#annotate-image')).boundingBox();
  // The bowl of frame 3 stands at about pixel (435, 335).
  await page.mouse.click(image.x + 435 * image.width / 640, image.y + 335 * image.height / 480);
  await page.waitForSelector('#annotate-image[data-labelled="1"]', {timeout: scaled(30000)});
  await page.click('#nudge-x-plus');
  await page.click('#refine');
  await page.waitForSelector('#annotate-objects .icp', {timeout: scaled(60000)});
  const fitness = Number((await page.$eval('#annotate-objects .icp', (e) => e.textContent)).match(/fitness ([\d.]+)/)[1]);
  assert.ok(fitness > 0.8, `ICP fitness ${fitness}`);
  await shoot('annotation');
});

// Every file under `dir`, by path relative to it.
function filesUnder(dir) {
  const out = {};
  const walk = (d) => {
    for (const entry of readdirSync(d)) {
      const path = join(d, entry);
      if (statSync(path).isDirectory()) walk(path);
      else out[relative(dir, path)] = new Uint8Array(readFileSync(path));
    }
  };
  walk(dir);
  return out;
}

test('a sequence annotated on the page is the dataset annotate sequence writes', async () => {
  const work = mkdtempSync(join(tmpdir(), 'afford_console_sequence_'));
  const sequence = join(work, 'sequence');
  assert.ok(process.env.ANNOTATION_BENCH, 'ANNOTATION_BENCH is not set: build with AFFORD_BUILD_BENCH=ON');
  const written = spawnSync(process.env.ANNOTATION_BENCH, ['write', sequence, '--frames', '5'], {encoding: 'utf8'});
  assert.equal(written.status, 0, written.stderr);
  // The sequence's table holds the demo models; nothing is recognised, so no views are made.
  const demo = await startAffordd(['--view-threads', '0']);
  const tab = await browser.newPage();
  tab.setDefaultTimeout(scaled(30000));
  try {
    await tab.setViewport({width: 1400, height: 1000});
    await tab.evaluateOnNewDocument((token) => sessionStorage.setItem('affordd-token', token), ADMIN_TOKEN);
    await tab.goto(demo.console + '#/annotate');
    await tab.waitForSelector('body[data-ready="true"]');
    await (await tab.$('#annotate-colour')).uploadFile(join(sequence, 'rgb/000000.png'));
    await (await tab.$('#annotate-depth')).uploadFile(join(sequence, 'depth/000000.png'));
    await (await tab.$('#annotate-poses')).uploadFile(join(sequence, 'truth/first_poses.json'));
    await tab.click('#annotate-load');
    await tab.waitForSelector('#annotate-image[data-labelled="6"]', {timeout: scaled(60000)});
    const names = readdirSync(join(sequence, 'rgb')).sort();
    await (await tab.$('#sequence-colour')).uploadFile(...names.map((n) => join(sequence, 'rgb', n)));
    await (await tab.$('#sequence-depth')).uploadFile(...names.map((n) => join(sequence, 'depth', n)));
    await tab.type('#marker-length', '0.05');
    await tab.click('#sequence-run');
    await tab.waitForSelector('#sequence-status[data-annotated]', {timeout: scaled(300000)});
    assert.equal(await tab.$eval('#sequence-status', (e) => e.dataset.annotated), '5');
    await tab.click('#sequence-next');
    assert.equal(await tab.$eval('#sequence-page', (e) => e.dataset.frame), '000001');
    if (SHOTS) {
      await new Promise((resolve) => setTimeout(resolve, 1500));
      await tab.screenshot({path: join(SHOTS, 'console-sequence.png'), fullPage: true});
    }
    // The zip the page saves, against the folder the CLI writes from the same frames.
    const downloads = join(work, 'downloads');
    mkdirSync(downloads);
    const cdp = await tab.createCDPSession();
    await cdp.send('Browser.setDownloadBehavior', {behavior: 'allow', downloadPath: downloads});
    await tab.click('#sequence-save');
    const zipPath = join(downloads, 'annotation.zip');
    for (let i = 0; i < 100 && !readdirSync(downloads).includes('annotation.zip'); ++i) {
      await new Promise((resolve) => setTimeout(resolve, 100));
    }
    const fromPage = unzipSync(new Uint8Array(readFileSync(zipPath)));
    demo.ctl(['annotate', 'sequence', sequence, '--poses', join(sequence, 'truth/first_poses.json'),
              '--marker-length', '0.05', '--out', join(work, 'cli'), '--fx', '525', '--fy', '525',
              '--cx', '319.5', '--cy', '239.5']);
    const fromCli = filesUnder(join(work, 'cli'));
    assert.deepEqual(Object.keys(fromPage).sort(), Object.keys(fromCli).sort());
    const decode = (bytes) => JSON.parse(new TextDecoder().decode(bytes));
    for (const path of Object.keys(fromCli)) {
      if (!path.endsWith('.json')) {
        assert.ok(Buffer.from(fromPage[path]).equals(Buffer.from(fromCli[path])), path);
        continue;
      }
      const [page, cli] = [decode(fromPage[path]), decode(fromCli[path])];
      if (path === 'annotation.json') delete page.seconds, delete cli.seconds;
      assert.deepEqual(page, cli, path);
    }
  } finally {
    await tab.close();
    await demo.stop();
    rmSync(work, {recursive: true, force: true});
  }
});
