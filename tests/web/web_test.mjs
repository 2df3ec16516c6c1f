// The operator page in a real headless Chromium (Debian's /usr/bin/chromium driven by puppeteer-core):
// flarerigd --sim --http serves it; the test runs a whole small session by clicking the page's buttons
// (start, confirm, degradation + note, a rejected shot answered retake then regt, pause now + resume),
// checks every verdict in the DOM and that every picture loads, that a second tab sees the same live
// state, that a request without the token gets 401 and a cross-origin POST is refused, and ends with
// an abort with a reason. Screenshots go to ARTIFACTS (default build/test-artifacts).
//   node web_test.mjs BIN_DIR [ARTIFACTS]
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import puppeteer from 'puppeteer-core';

const binDir = path.resolve(process.argv[2] || 'build/bin');
const artifacts = path.resolve(process.argv[3] || 'build/test-artifacts');
fs.mkdirSync(artifacts, { recursive: true });
const root = fs.mkdtempSync(path.join(os.tmpdir(), 'flarerig-web-'));
let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// ---- the daemon ------------------------------------------------------------------------------------
// bump@4: capture 4 (the first shot of degradation 2) finds the camera moved, and it stays moved: the
// page answers retake (rejected again, "the camera really moved"), then regt (a new GT).
const daemon = spawn(path.join(binDir, 'flarerigd'), ['--root', path.join(root, 'ds'), '--sim', '--sim-size', '640x427', '--sim-faults', 'bump@4',
  '--sim-capture-ms', '400', '--socket', path.join(root, 'flarerigd.sock'), '--http', '127.0.0.1:0'], { stdio: ['ignore', 'pipe', 'pipe'] });
let daemonLog = '';
daemon.stderr.on('data', (d) => { daemonLog += d; });
const url = await new Promise((resolve, reject) => {
  let out = '';
  const t = setTimeout(() => reject(new Error(`flarerigd printed no URL:\n${daemonLog}`)), 20000);
  daemon.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/open the operator page: (\S+)/);
    if (m) { clearTimeout(t); resolve(m[1]); }
  });
  daemon.on('exit', (code) => reject(new Error(`flarerigd exited ${code}:\n${daemonLog}`)));
});
const base = new URL(url).origin;
const token = new URL(url).searchParams.get('token');
console.log(`page at ${base}`);

let browser;
try {
  // ---- the token file and the access checks, outside the browser ---------------------------------------
  const tokenFile = path.join(root, 'flarerigd-http.token');
  check(fs.readFileSync(tokenFile, 'utf8').trim() === token, 'the token file holds the printed token');
  check((fs.statSync(tokenFile).mode & 0o777) === 0o600, 'the token file is mode 0600');
  let r = await fetch(`${base}/api/status`);
  check(r.status === 401, `GET /api/status without the token: 401 (got ${r.status})`);
  r = await fetch(`${base}/`);
  check(r.status === 401, `GET / without the token: 401 (got ${r.status})`);
  r = await fetch(`${base}/api/pause`, { method: 'POST', headers: { Cookie: `flarerig_token=${token}` }, body: '{}' });
  check(r.status === 401, `POST with the cookie but not the header: 401 (got ${r.status})`);
  r = await fetch(`${base}/api/pause`, { method: 'POST', headers: { 'X-Flarerig-Token': token, Origin: 'http://evil.example' }, body: '{}' });
  check(r.status === 403, `POST with the token from another Origin: 403 (got ${r.status})`);
  const rebound = await new Promise((resolve, reject) => {
    const u = new URL(base);  // fetch() sets Host from the URL: a raw request can say another name
    http.get({ host: u.hostname, port: u.port, path: '/api/status', headers: { 'X-Flarerig-Token': token, Host: `rebound.example:${u.port}` } },
      (res) => { res.resume(); resolve(res.statusCode); }).on('error', reject);
  });
  check(rebound === 403, `a request for another Host name (DNS rebinding): 403 (got ${rebound})`);
  r = await fetch(`${base}/api/confirm`, { method: 'POST', headers: { 'X-Flarerig-Token': token }, body: '{"degradation": 3}' });
  let body = await r.json();
  check(r.status === 400 && body.error.message === "parameter 'degradation' must be a string", `the socket's validation and text: ${JSON.stringify(body.error)}`);
  r = await fetch(`${base}/api/frobnicate`, { method: 'POST', headers: { 'X-Flarerig-Token': token }, body: '{}' });
  body = await r.json();
  check(r.status === 400 && body.error.message.startsWith("unknown method 'frobnicate'"), `unknown method: ${body.error.message}`);
  r = await fetch(`${base}/api/confirm`, { method: 'POST', headers: { 'X-Flarerig-Token': token }, body: '[1' });
  body = await r.json();
  check(r.status === 400 && body.error.message === 'invalid JSON', `invalid JSON: ${body.error.message}`);

  // ---- the browser ---------------------------------------------------------------------------------------
  browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    protocolTimeout: 60000,
    userDataDir: fs.mkdtempSync(path.join(os.tmpdir(), 'flarerig-chromium-')),
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
  const page = await browser.newPage();
  await page.setViewport({ width: 1400, height: 1000 });
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  // Before the first status arrives the page says it is connecting, not "No session." (a screenshot
  // taken at load must not show a dataset with nothing open when a session is running).
  const served = await (await fetch(`${base}/`, { headers: { Cookie: `flarerig_token=${token}` } })).text();
  check(served.includes('Connecting to flarerigd') && !served.includes('No session.'), 'the page as served says "Connecting to flarerigd", not "No session."');
  await page.goto(url, { waitUntil: 'networkidle2' });
  check(!page.url().includes('token='), `the token left the address bar (${page.url()})`);
  await page.waitForSelector('#link.up', { timeout: 10000 });
  const second = await browser.newPage();
  await second.setViewport({ width: 1400, height: 1000 });
  await second.goto(`${base}/`, { waitUntil: 'networkidle2' });  // the cookie from the first visit
  await second.waitForSelector('#link.up', { timeout: 10000 });
  check(true, 'a second tab opens with the cookie and its event stream is live');

  // A background tab cannot be captured: bring the page to the front first.
  async function screenshot(p, name, fullPage = false) {
    await p.bringToFront();
    await p.screenshot({ path: path.join(artifacts, name), fullPage });
  }
  // A click on a control the page may re-render at that moment (an event arrived): puppeteer finds the
  // node, then clicks it; if the page replaced it in between, find it again (a user's second look).
  async function press(p, selector) {
    for (let attempt = 1; ; attempt++) {
      try {
        await p.click(selector);
        return;
      } catch (e) {
        if (attempt >= 5 || !/detached|not clickable|no node/i.test(String(e))) throw e;
        await new Promise((r) => setTimeout(r, 100));
      }
    }
  }
  const stateOf = (p) => p.$eval('#state', (e) => e.dataset.state);
  const promptKind = (p) => p.$eval('#prompt-text', (e) => e.dataset.kind);
  async function waitState(p, states, timeout = 30000) {
    await p.waitForFunction((s) => s.includes(document.querySelector('#state').dataset.state), { polling: 100, timeout }, states);
    return stateOf(p);
  }
  async function sameInSecondTab(what) {
    const want = await stateOf(page);
    const wantLine = await page.$eval('#progress', (e) => e.textContent);
    await second.bringToFront();  // a hidden tab's polling is throttled; its DOM was updated meanwhile
    try {
      await second.waitForFunction((s, l) => document.querySelector('#state').dataset.state === s && document.querySelector('#progress').textContent === l,
        { timeout: 5000 }, want, wantLine);
      check(true, `second tab shows the same state (${want}, ${wantLine}) ${what}`);
    } catch (e) {
      check(false, `second tab shows ${await stateOf(second)} / ${await second.$eval('#progress', (e) => e.textContent)}, not ${want} / ${wantLine} ${what}`);
    }
    await page.bringToFront();
  }

  async function allImagesLoaded(p, scope, what) {
    await p.waitForFunction((sel) => [...document.querySelectorAll(`${sel} img`)].every((i) => i.complete), { polling: 100, timeout: 30000 }, scope);
    const imgs = await p.$$eval(`${scope} img`, (is) => is.map((i) => ({ src: i.getAttribute('src').slice(0, 60), w: i.naturalWidth, h: i.naturalHeight })));
    const bad = imgs.filter((i) => !(i.w > 0 && i.h > 0));
    check(imgs.length > 0 && bad.length === 0, `${what}: ${imgs.length} picture(s) loaded${bad.length ? `, broken: ${JSON.stringify(bad)}` : ''}`);
    return imgs;
  }
  // Start a 1 scene x 2 degradations x 2 shots session from the form.
  await page.waitForSelector('#start-form:not([hidden])');
  await page.$eval('#start-operator', (e) => { e.value = 'night-owl'; });
  await page.$eval('#start-degradations', (e) => { e.value = '2'; });
  await page.$eval('#start-shots', (e) => { e.value = '2'; });
  await screenshot(page, 'web-01-idle.png');
  await page.click('#btn-start');
  await waitState(page, ['awaiting_operator']);
  check((await promptKind(page)) === 'clean', 'after start the prompt is clean');
  await sameInSecondTab('after start');
  await screenshot(page, 'web-02-clean.png');

  const seenVerdicts = new Set();
  const seenPrompts = [];
  let pausedOnce = false, degradations = 0, skipped = false, retook = false, regt = false, recommendedRegt = false;
  for (let step = 0; step < 40; ++step) {
    const s = await waitState(page, ['awaiting_operator', 'done', 'running', 'paused', 'suspended'], 60000);
    if (s === 'done') break;
    if (s === 'running') {
      if (!pausedOnce && degradations === 1) {
        // Pause now during the first series of shots, then resume: the cut-short shot is shot again.
        await press(page, '#btn-pause-now');
        await waitState(page, ['paused'], 15000);
        pausedOnce = true;
        await sameInSecondTab('while paused');
        await screenshot(page, 'web-04-paused.png');
        await press(page, '#btn-resume');
        await waitState(page, ['running', 'awaiting_operator', 'done'], 15000);
        continue;
      }
      await page.waitForFunction(() => document.querySelector('#state').dataset.state !== 'running', { polling: 100, timeout: 60000 });
      continue;
    }
    if (s === 'suspended' || s === 'paused') {
      await press(page, '#btn-resume');
      await sleep(200);
      continue;
    }
    const kind = await promptKind(page);
    seenPrompts.push(kind);
    const lastVerdict = await page.$eval('#shot-view', (e) => { const v = e.querySelector('[data-verdict]'); return v ? v.dataset.verdict : null; });
    if (lastVerdict) seenVerdicts.add(lastVerdict);
    if (kind === 'degrade') {
      degradations++;
      await page.select('#degradation', degradations === 1 ? 'oil' : 'fingerprint');
      await page.$eval('#note', (e, n) => { e.value = n; }, `note ${degradations}`);
      if (degradations === 1) await screenshot(page, 'web-03-degrade.png');
      await press(page, '#answer-confirm');
    } else if (kind === 'rejected' || kind === 'undetermined') {
      await page.waitForSelector('#shot-view [data-verdict]');
      await page.waitForSelector('#shot-view .check-image');
      await allImagesLoaded(page, '#shot-view', `the ${kind} shot`);
      await screenshot(page, `web-05-${kind}-${retook ? 'again' : 'first'}.png`);
      // The first rejected shot is skipped (its grid cell must not stay "to shoot"), the next retaken; when
      // it is rejected again with the same motion the page recommends regt (first, marked), and it is pressed.
      if (!skipped) { skipped = true; await press(page, '#answer-skip'); }
      else if (!retook) { retook = true; await press(page, '#answer-retake'); }
      else {
        recommendedRegt = await page.$eval('#answers', (a) => a.firstElementChild.id === 'answer-regt' && a.firstElementChild.classList.contains('recommended'));
        regt = true;
        await press(page, '#answer-regt');
      }
    } else {
      await press(page, '#answer-confirm');
    }
    await page.waitForFunction((k) => document.querySelector('#prompt-text').dataset.kind !== k || document.querySelector('#state').dataset.state !== 'awaiting_operator',
      { timeout: 30000 }, kind);
  }
  check((await stateOf(page)) === 'done', `the session ran to done from the page (prompts: ${seenPrompts.join(' ')})`);
  check(pausedOnce, 'pause now and resume were clicked during a series');
  check(skipped && retook && regt, 'rejected shots were answered skip, retake, then regt');
  check(recommendedRegt, 'after the same motion again the page recommends regt: first and marked');
  await sameInSecondTab('at the end');
  await page.waitForSelector('#summary-counts');
  await page.waitForSelector('#shot-view .check-image');
  const shotImgs = await allImagesLoaded(page, '#shot-view', 'last shot (GT, flare, check)');
  await screenshot(page, 'web-06-done.png', true);

  // The grid: each pair a cell coloured by its verdict.
  await page.waitForFunction(() => document.querySelectorAll('#grid [data-pair]').length >= 5, { polling: 100, timeout: 10000 });
  const cells = await page.$$eval('#grid [data-pair]', (cs) => cs.map((c) => ({ pair: c.dataset.pair, verdict: c.dataset.verdict, cls: c.className })));
  const accepted = cells.filter((c) => c.verdict === 'accepted').length, rejected = cells.filter((c) => c.verdict === 'rejected').length;
  check(accepted === 3, `grid: 3 accepted pairs, one shot skipped (got ${accepted})`);
  const leftover = await page.$$eval('#grid .cell', (cs) => ({ planned: cs.filter((c) => c.classList.contains('v-planned')).length,
    skippedCells: cs.filter((c) => c.classList.contains('v-skipped')).length }));
  check(leftover.planned === 0 && leftover.skippedCells === 1, `a finished session's grid: the skipped shot is marked skipped, nothing "to shoot" (${JSON.stringify(leftover)})`);
  check(rejected >= 2, `grid: the rejected shots are there too (got ${rejected})`);
  check(cells.every((c) => c.cls.includes(c.verdict === 'accepted' ? 'v-accepted' : 'v-rejected') || c.cls.includes('v-undetermined')), 'grid cells are coloured by verdict');
  const api = await (await fetch(`${base}/api/catalog/pairs?session=1&verdict=all`, { headers: { 'X-Flarerig-Token': token } })).json();
  check(api.result.length === cells.length && api.result.every((p) => cells.some((c) => Number(c.pair) === p.pair_id && c.verdict === p.verdict)),
    'the grid shows every catalogued pair with its verdict');
  check(seenVerdicts.has('static') || seenVerdicts.has('moved'), `last-shot verdicts shown on the way: ${[...seenVerdicts].join(', ')}`);

  check(shotImgs.length === 3, `a flare shot shows GT, flare and the check (${shotImgs.length})`);
  check(shotImgs.every((i) => Math.max(i.w, i.h) <= 1280) && shotImgs.slice(0, 2).every((i) => Math.max(i.w, i.h) <= 640), 'thumbnails are at most 640 px');
  check((await page.$$('#shot-view svg.marks circle')).length > 0, 'light sources are circled on the last shot');

  // A grid cell opens its pair.
  await page.click(`#grid [data-pair="${cells[0].pair}"]`);
  await page.waitForSelector('#pair-dialog[open] #pair-view img');
  await allImagesLoaded(page, '#pair-view', `pair ${cells[0].pair} from the grid`);
  await screenshot(page, 'web-07-pair.png');
  await page.click('#pair-dialog .close');

  // The catalogue: sessions -> scenes -> pairs with thumbnails, and a filter.
  await page.click('button[data-tab="catalog"]');
  await page.waitForSelector('#sessions tr.clickable');
  await page.click('#sessions tr.clickable');
  await page.waitForSelector('#scenes tr.clickable');
  await page.waitForFunction(() => document.querySelectorAll('#pairs tr.clickable').length > 0);
  await allImagesLoaded(page, '#pairs', 'catalogue pair thumbnails');
  await page.select('#pair-filter select[name="verdict"]', 'rejected');
  await page.click('#pair-filter button[type="submit"]');
  await page.waitForFunction((n) => document.querySelectorAll('#pairs tr.clickable').length === n
    && [...document.querySelectorAll('#pairs [data-verdict]')].every((v) => v.dataset.verdict === 'rejected'), { timeout: 10000 }, rejected);
  check(true, `the verdict filter shows the ${rejected} rejected pairs only`);
  await screenshot(page, 'web-08-catalogue.png', true);

  // The report, framed in the page.
  await page.click('button[data-tab="report"]');
  const frame = await (await page.waitForSelector('#report-frame')).contentFrame();
  await frame.waitForSelector('#counts');
  const counts = await frame.$eval('#counts', (e) => e.textContent);
  check(counts.includes('3 accepted') && counts.includes(`${rejected} rejected`), `report counts: ${counts}`);
  await screenshot(page, 'web-09-report.png');

  // A cross-origin POST from a page elsewhere (another port of the same machine: same-site, so a lax
  // cookie would even be sent) must not change anything.
  const evil = http.createServer((req, res) => {
    res.setHeader('Content-Type', 'text/html');
    res.end(`<form id=f method=post action="${base}/api/start" enctype="text/plain"><input name='{"plan":{"operator":"evil","scenes":1,"degradations":1,"shots":1},"x":"' value='"}'></form>
      <script>fetch("${base}/api/start",{method:"POST",credentials:"include",headers:{"X-Flarerig-Token":"guess"},body:"{}"}).then(r=>document.title="fetch "+r.status).catch(e=>{document.title="fetch refused";document.getElementById("f").submit();});</script>`);
  });
  await new Promise((r) => evil.listen(0, '127.0.0.1', r));
  const evilPage = await browser.newPage();
  const posted = [];
  evilPage.on('response', (resp) => { if (resp.url().startsWith(`${base}/api/`)) posted.push(resp.status()); });
  await evilPage.goto(`http://127.0.0.1:${evil.address().port}/`);
  await sleep(1500);
  const st = await (await fetch(`${base}/api/status`, { headers: { 'X-Flarerig-Token': token } })).json();
  check(st.result.state === 'done' && st.result.session_id === 1, `a cross-origin POST changed nothing (state ${st.result.state}, responses ${JSON.stringify(posted)})`);
  check(posted.length > 0 && posted.every((s) => s === 403), `the cross-origin requests were refused with 403 (${JSON.stringify(posted)})`);
  await evilPage.close();
  evil.close();
  await page.bringToFront();

  // A second session from the page, aborted with a reason.
  await page.click('button[data-tab="night"]');
  await page.click('#btn-start');
  await waitState(page, ['awaiting_operator']);
  await page.click('#btn-abort');
  check(await page.$eval('#error', (e) => !e.hidden && e.textContent.includes('reason')), 'abort without a reason asks for one');
  await page.type('#abort-reason', 'clouds');
  await page.click('#btn-abort');
  await waitState(page, ['aborted']);
  await sameInSecondTab('after the abort');
  const sessions = await (await fetch(`${base}/api/catalog/sessions`, { headers: { 'X-Flarerig-Token': token } })).json();
  check(sessions.result.some((s) => s.session_id === 2 && s.status === 'aborted' && s.abort_reason === 'clouds'), 'the abort reason is in the catalogue');
  await screenshot(page, 'web-10-aborted.png');

  // A calibration run on the same daemon (the oil 20 mm before the stop: the similarity fades), then the
  // Calibration tab shows what `catalog calibration` shows first: the field radius and the fitted d, and
  // the points numbered from 1 in its columns.
  const cal = spawn(path.join(binDir, 'flarerig'), ['--socket', path.join(root, 'flarerigd.sock'), 'calibrate', '--lens-state', 'oil:d=20', '--grid', '3x2',
    '--brackets', '1/10000,1/100,1', '--settle-ms', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
  const calCode = await new Promise((r) => cal.on('exit', r));
  check(calCode === 0, `flarerig calibrate on the daemon finished (exit ${calCode})`);
  await page.click('button[data-tab="calibration"]');
  await page.waitForSelector('#calibrations tr.clickable');
  const heads = await page.$$eval('#calibrations th', (ths) => ths.map((t) => t.textContent));
  check(heads[0] === 'run' && heads.includes('field radius') && heads.includes('fitted d'), `calibration runs: run, field radius, fitted d columns (${heads.join(', ')})`);
  await page.click('#calibrations tr.clickable');
  await page.waitForFunction(() => document.querySelectorAll('#calibration-points tr').length > 1, { timeout: 10000 });
  const field = await page.$eval('#calibration-field', (e) => e.textContent);
  check(/^Field radius/.test(field) && /fitted d \d/.test(field), `the run opens with its field radius and fitted d: ${field}`);
  const firstPoint = await page.$eval('#calibration-points tr:nth-child(2) td', (e) => e.textContent);
  const pointHead = await page.$eval('#calibration-points th', (e) => e.textContent);
  check(pointHead === 'point' && firstPoint === '1', `calibration points numbered from 1 as calibrate prints them (${pointHead} ${firstPoint})`);
  await allImagesLoaded(page, '#calibration-run', 'heatmap and contact sheet');
  await screenshot(page, 'web-11-calibration.png', true);
  check(consoleErrors.length === 0, `no errors in the page's console${consoleErrors.length ? ': ' + consoleErrors.join(' | ') : ''}`);

  // The thumbnail cache is outside what verify checks.
  check(fs.readdirSync(path.join(root, 'ds', '.cache', 'thumbs')).some((f) => f.endsWith('.jpg')), 'thumbnails are cached under ROOT/.cache/thumbs');
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failures++;
} finally {
  if (browser) await browser.close();
  daemon.kill('SIGTERM');
  await new Promise((r) => { if (daemon.exitCode !== null) r(); else daemon.on('exit', r); });
  if (failures) console.log(`--- flarerigd log ---\n${daemonLog.slice(-6000)}`);
  fs.rmSync(root, { recursive: true, force: true });
}
console.log(failures ? `${failures} check(s) failed` : 'all web checks passed');
process.exit(failures ? 1 : 0);
