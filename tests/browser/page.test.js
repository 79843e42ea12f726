#!/usr/bin/env node
/* tests/browser/page.test.js — the planning page (issue #20) in Debian's chromium, headless,
 * driven by playwright-core against a real myoshared on 127.0.0.1 (suite 'browser').
 *
 * usage: node page.test.js GROUP MYOSHARED SOURCE_ROOT OUTDIR
 *
 *   page   without tokens: the page loads (size under 300 kB, every request to the daemon's own
 *          origin, the security headers); the paper's fatigue scenario
 *          (api/examples/paper-fatigue.json) typed in and submitted: progress events arrive,
 *          the stream is dropped once and resumed with Last-Event-ID (no event twice), the
 *          plots are drawn with the right number of series and rows; the time from the
 *          result's arrival to the first plot is measured (reported, not asserted); a second
 *          plan (activation) beside it; the finished job reopened from "My jobs" after a
 *          reload; its JSON downloaded; a long job (api/examples/cancel/fine-grid-fatigue.json)
 *          cancelled while it runs; a muscle with a negative force submitted and the error
 *          shown at that field; every control labelled; readable at tablet size; no console
 *          error but the expected ones
 *   token  with --auth-tokens: the page asks for the token, works once it is typed, keeps it
 *          for the tab (sessionStorage) only; a wrong token is said so at the field
 *   cors   a front-end page on another origin (a server of this test, on 127.0.0.1): with
 *          --cors-origin it submits (preflight with Authorization), reads Location, streams
 *          the events with Last-Event-ID and reads the result; a page of an origin not listed
 *          is refused by the browser and its job never reaches the daemon
 *
 * Screenshots go to OUTDIR. Exit 0 pass, 1 fail, 77 skip: without chromium or playwright-core
 * (deploy/install-deps.sh installs both) the test is skipped, but fails when CI=true, so that
 * CI never passes without having run it; under valgrind (MYO_TEST_VALGRIND) it is skipped (a
 * browser against a daemon 30x slower measures nothing).
 */
'use strict';

const fs = require('fs');
const http = require('http');
const os = require('os');
const path = require('path');
const { spawn } = require('child_process');

const [group, exe, root, outdir] = process.argv.slice(2);
const CHROMIUM = '/usr/bin/chromium';
const SLOW = Number(process.env.MYO_TEST_SLOW || '1');

function skip(why) {
    if (process.env.CI === 'true') {
        console.error(`FAIL: ${why}, and CI=true: the browser tests must run in CI ` +
            '(deploy/install-deps.sh installs chromium and playwright-core)');
        process.exit(1);
    }
    console.log(`SKIP: ${why}`);
    process.exit(77);
}

if (!group || !exe || !root || !outdir) {
    console.error('usage: page.test.js GROUP MYOSHARED SOURCE_ROOT OUTDIR');
    process.exit(99);
}
if (process.env.MYO_TEST_VALGRIND) {
    /* a reason, not a missing tool: skipped in CI too */
    console.log('SKIP: under valgrind the daemon is ~30x slower: a browser test there measures nothing');
    process.exit(77);
}
if (!fs.existsSync(CHROMIUM))
    skip(`${CHROMIUM} is missing (Debian package chromium)`);
let chromium;
try {
    ({ chromium } = require(path.join(root, 'tools', 'node_modules', 'playwright-core')));
} catch (e) {
    skip('playwright-core is missing from tools/ (deploy/install-deps.sh installs it)');
}
fs.mkdirSync(outdir, { recursive: true });

/* ------------------------------------------------------------------ checks */

let passed = 0;
let failed = 0;

function ok(cond, what) {
    if (cond)
        passed++;
    else {
        failed++;
        console.log(`FAIL [${group}] ${what}`);
    }
    return !!cond;
}

function eq(got, want, what) {
    return ok(JSON.stringify(got) === JSON.stringify(want),
        `${what}: got ${JSON.stringify(got)}, want ${JSON.stringify(want)}`);
}

/* ------------------------------------------------------------------ the daemon */

const tmpdirs = [];

function mkdtemp(prefix) {
    const d = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
    tmpdirs.push(d);
    return d;
}

async function sleep(ms) {
    return new Promise((r) => setTimeout(r, ms));
}

/* myoshared on 127.0.0.1 port 0 (--port-file), its own job store, no rate limit. */
async function startDaemon(args) {
    const tmp = mkdtemp('myoshare-browser-');
    const portFile = path.join(tmp, 'port');
    const log = fs.openSync(path.join(tmp, 'stderr.log'), 'w');
    const proc = spawn(exe, ['--listen', '127.0.0.1:0', '--port-file', portFile, '--data-dir',
        path.join(tmp, 'data'), '--workers', '2', '--rate-limit', '0',
        '--max-streams-per-client', '0'].concat(args || []),
    { stdio: ['ignore', 'ignore', log] });
    let exited = null;
    proc.on('exit', (code) => { exited = code; });
    const deadline = Date.now() + 20000 * SLOW;
    let port = null;
    while (Date.now() < deadline && port === null && exited === null) {
        try {
            const t = fs.readFileSync(portFile, 'utf8');
            if (t.endsWith('\n'))
                port = Number(t);
        } catch (e) { /* not yet */ }
        if (port === null)
            await sleep(20);
    }
    if (port === null)
        throw new Error('the daemon did not start:\n' + fs.readFileSync(path.join(tmp, 'stderr.log'), 'utf8'));
    const d = {
        proc, port, tmp, url: `http://127.0.0.1:${port}`,
        logText: () => fs.readFileSync(path.join(tmp, 'stderr.log'), 'utf8'),
        stop: async () => {
            if (exited !== null)
                return exited;
            proc.kill('SIGTERM');
            const until = Date.now() + 30000 * SLOW;
            while (exited === null && Date.now() < until)
                await sleep(20);
            if (exited === null)
                proc.kill('SIGKILL');
            return exited;
        },
    };
    /* ready: a worker is up */
    while (Date.now() < deadline) {
        const r = await request(d, 'GET', '/readyz', null, d.readyHeaders || {});
        if (r.status === 200 || r.status === 401)
            break;
        await sleep(50);
    }
    return d;
}

/* Stops the daemon: exit 0 after its drain, and no sanitizer report in its log. */
async function finish(d) {
    eq(await d.stop(), 0, 'daemon exit status');
    const bad = d.logText().split('\n').filter((l) => /Sanitizer|runtime error:/.test(l));
    eq(bad, [], 'sanitizer reports in the daemon\'s log');
}

/* A plain HTTP request from the test itself (not the browser): {status, headers, body}. */
function request(d, method, p, body, headers) {
    return new Promise((resolve) => {
        const data = body === null || body === undefined ? null : Buffer.from(JSON.stringify(body));
        const h = Object.assign({}, headers || {});
        if (data !== null) {
            h['Content-Type'] = 'application/json';
            h['Content-Length'] = data.length;
        }
        const req = http.request({ host: '127.0.0.1', port: d.port, method, path: p, headers: h },
            (res) => {
                const chunks = [];
                res.on('data', (c) => chunks.push(c));
                res.on('end', () => resolve({ status: res.statusCode, headers: res.headers,
                    body: Buffer.concat(chunks).toString('utf8') }));
            });
        req.on('error', (e) => resolve({ status: 0, headers: {}, body: String(e) }));
        if (data !== null)
            req.write(data);
        req.end();
    });
}

async function jobDoc(d, id, headers) {
    const r = await request(d, 'GET', `/v1/jobs/${id}`, null, headers);
    return r.status === 200 ? JSON.parse(r.body) : null;
}

/* ------------------------------------------------------------------ the browser */

async function launch() {
    /* root in a container: chromium's sandbox needs user namespaces it may not have */
    return chromium.launch({ executablePath: CHROMIUM, headless: true,
        args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'] });
}

/* A page that records console errors, page errors and every request's URL. */
async function openPage(browser, url, opts) {
    const context = await browser.newContext(Object.assign({
        viewport: { width: 1280, height: 800 }, acceptDownloads: true }, opts || {}));
    const page = await context.newPage();
    const rec = { errors: [], requests: [], allowed: [] };
    page.on('console', (m) => {
        if (m.type() !== 'error')
            return;
        const text = m.text();
        if (rec.allowed.some((re) => re.test(text)))
            return;
        rec.errors.push(text);
    });
    page.on('pageerror', (e) => rec.errors.push('page error: ' + e.message));
    page.on('request', (r) => rec.requests.push({ url: r.url(), method: r.method(),
        headers: r.headers() }));
    page.setDefaultTimeout(60000 * SLOW);
    if (url)
        await page.goto(url);
    return { context, page, rec };
}

async function shot(page, name) {
    await page.screenshot({ path: path.join(outdir, `${group}-${name}.png`), fullPage: true });
}

async function openDetails(page) {
    if (!(await page.locator('details').evaluate((el) => el.open)))
        await page.click('details summary');
}

/* Types a request document into the form, the way a person would. */
async function fillPlan(page, req) {
    await openDetails(page);
    if (req.preset) {
        await page.selectOption('#preset', req.preset);
    } else {
        const want = req.muscles.length;
        let have = await page.locator('#muscles tbody tr').count();
        while (have > want) {
            await page.click(`#muscles tbody tr:nth-child(${have}) button.remove`);
            have--;
        }
        while (have < want) {
            await page.click('#add-muscle');
            have++;
        }
        if (req.muscles.some((m) => m.fatigue || m.recruitment || m.fibre_length_norm !== undefined))
            await page.check('#show-model');
        for (const [i, m] of req.muscles.entries()) {
            const f = m.fatigue || {};
            const rc = m.recruitment || {};
            const cells = { name: m.name, f0max_n: m.f0max_n, moment_arm_m: m.moment_arm_m,
                max_excitation: m.max_excitation, a: rc.a, b: rc.b, kf: f.kf, kr: f.kr,
                ld: f.ld, lr: f.lr, fibre_length_norm: m.fibre_length_norm,
                fibre_velocity_norm: m.fibre_velocity_norm };
            for (const [k, v] of Object.entries(cells))
                await page.fill(`#m-${i}-${k}`, v === undefined ? '' : String(v));
            await page.selectOption(`#m-${i}-order`, rc.order || 'normal');
        }
        const load = req.load || {};
        for (const k of ['weight_n', 'com_distance_m', 'inertia_kgm2', 'elbow_angle_deg'])
            await page.fill(`#${k}`, load[k] === undefined ? '' : String(load[k]));
    }
    await page.selectOption('#objective_kind', req.objective.kind);
    await page.selectOption('#exponent', String(req.objective.exponent || 3));
    await page.fill('#horizon_s', String(req.horizon_s));
    const disc = req.discretization || {};
    await page.selectOption('#method', disc.method || 'collocation');
    await page.fill('#intervals', disc.intervals === undefined ? '' : String(disc.intervals));
    await page.selectOption('#initial_kind', (req.initial_state || {}).kind || 'holding');
    if (req.solver && req.solver.time_limit_s)
        await page.fill('#time_limit_s', String(req.solver.time_limit_s));
}

/* The canonical form of what the page would send (myoshare validate's, through the daemon:
 * the page's request and the file must be the same job). */
async function pageRequest(page) {
    return page.evaluate(() => window.myoshare.buildRequest());
}

async function waitState(page, re, timeout) {
    await page.waitForFunction((src) => new RegExp(src).test(document.getElementById('state').textContent),
        re.source, { timeout: (timeout || 120) * 1000 * SLOW });
}

async function slotInfo(page, slot) {
    return page.evaluate((s) => {
        const box = document.querySelector(`#slot-${s} .slot-body`);
        const plots = Array.from(box.querySelectorAll('.plot'));
        const g = window.myoshare.slots[s];
        return {
            job: box.dataset.job || null,
            series: plots.map((p) => Number(p.dataset.series)),
            canvases: plots.map((p) => p.querySelectorAll('canvas').length),
            rows: g ? g.graphs.map((x) => x.numRows()) : [],
            columns: g ? g.graphs.map((x) => x.numColumns() - 1) : [],
        };
    }, slot);
}

/* ------------------------------------------------------------------ group page */

async function groupPage(browser) {
    const d = await startDaemon([]);
    const { page, rec } = await openPage(browser, null);
    try {
        /* the page load: its size, its origin, its headers */
        const sizes = {};
        page.on('response', async (r) => {
            try {
                sizes[new URL(r.url()).pathname] = (await r.body()).length;
            } catch (e) { /* a stream */ }
        });
        const res = await page.goto(d.url + '/');
        eq(res.status(), 200, 'GET / status');
        const h = res.headers();
        ok(/default-src 'none'/.test(h['content-security-policy'] || '') &&
            /script-src 'self'/.test(h['content-security-policy']) &&
            !/unsafe-inline/.test(h['content-security-policy']),
        `a strict Content-Security-Policy: ${h['content-security-policy']}`);
        eq(h['x-content-type-options'], 'nosniff', 'X-Content-Type-Options');
        eq(h['x-frame-options'], 'DENY', 'X-Frame-Options');
        await page.waitForFunction(() => document.getElementById('m-0-name') !== null &&
            document.getElementById('m-0-name').value === 'BIC');
        await page.waitForLoadState('networkidle');
        const load = ['/', '/app.js', '/app.css', '/lib/dygraph.min.js', '/lib/dygraph.min.css']
            .map((p) => sizes[p] || 0);
        const loadBytes = load.reduce((a, b) => a + b, 0);
        console.log(`page load: ${loadBytes} bytes (${JSON.stringify(load)}: /, app.js, app.css, ` +
            'dygraph.min.js, dygraph.min.css)');
        ok(load.every((n) => n > 0), `every file of the page was loaded: ${JSON.stringify(sizes)}`);
        ok(loadBytes < 300 * 1024, `the page load is under 300 kB: ${loadBytes} bytes`);
        ok(await page.evaluate(() => typeof Dygraph === 'function'), 'the charting library loaded');

        /* every control has a label (its <label>, or aria-label) and is reachable by Tab */
        const unlabelled = await page.evaluate(() => Array.from(
            document.querySelectorAll('input, select, button, textarea')).filter((el) =>
            !(el.labels && el.labels.length > 0) && !el.getAttribute('aria-label') &&
            !el.getAttribute('aria-labelledby') && el.textContent.trim() === '').map((el) =>
            el.id || el.outerHTML.slice(0, 60)));
        eq(unlabelled, [], 'controls without a label');
        const negTab = await page.evaluate(() => document.querySelectorAll('[tabindex^="-"]:not(#summary)').length);
        eq(negTab, 0, 'no control taken out of the tab order');

        /* the keyboard alone: Tab from the token field reaches the muscle table, the load,
         * the objective and Solve, each focused control visible */
        await page.focus('#token');
        const order = [];
        for (let i = 0; i < 120 && order.indexOf('submit') < 0; i++) {
            await page.keyboard.press('Tab');
            order.push(await page.evaluate(() => {
                const el = document.activeElement;
                const r = el.getBoundingClientRect();
                return (r.width > 0 && r.height > 0 ? '' : 'INVISIBLE:') + (el.id || el.tagName);
            }));
        }
        ok(['preset', 'm-0-name', 'm-2-moment_arm_m', 'weight_n', 'horizon_s', 'objective_kind',
            'initial_kind', 'submit'].every((id) => order.indexOf(id) >= 0),
        `Tab reaches every part of the form: ${order.join(' ')}`);
        eq(order.filter((x) => x.startsWith('INVISIBLE:')), [], 'no invisible control in the tab order');

        /* what a newcomer gets without typing anything: the paper's fatigue scenario */
        const paper = JSON.parse(fs.readFileSync(path.join(root, 'api/examples/paper-fatigue.json'), 'utf8'));
        const first = await pageRequest(page);
        /* the preset's arms are functions of the angle (Pigeon et al. 1996), the example's
         * Table 1's constants: at the load's 90 deg they are the same numbers */
        const armAt = (a, deg) => {
            if (a === null || typeof a !== 'object')
                return a;
            const x = (a.angle_unit === 'rad' ? deg * Math.PI / 180 : deg) - (a.origin || 0);
            return a.coefficients_m.reduceRight((r, c) => c + x * r, 0);
        };
        ok(first.muscles.every((m) => typeof m.moment_arm_m === 'object'),
            'the preset\'s moment arms reach the request as functions of the angle');
        for (const m of first.muscles)
            m.moment_arm_m = armAt(m.moment_arm_m, first.load.elbow_angle_deg);
        eq([first.muscles.map((m) => [m.name, m.f0max_n, m.moment_arm_m, m.fatigue, m.recruitment]),
            first.load, first.objective, first.horizon_s, first.initial_state.kind,
            first.discretization.method, first.discretization.intervals || 300],
        [paper.muscles.map((m) => [m.name, m.f0max_n, m.moment_arm_m, m.fatigue, m.recruitment]),
            paper.load, paper.objective, paper.horizon_s, paper.initial_state.kind,
            paper.discretization.method, paper.discretization.intervals],
        'the page opens on the paper\'s fatigue scenario (api/examples/paper-fatigue.json)');
        /* ... and the same typed in, as a person would */
        await fillPlan(page, paper);
        const sent = await pageRequest(page);
        eq(sent.muscles.map((m) => [m.name, m.f0max_n, m.moment_arm_m]),
            paper.muscles.map((m) => [m.name, m.f0max_n, m.moment_arm_m]), 'the muscles the page sends');
        eq([sent.objective, sent.horizon_s, sent.discretization.intervals, sent.initial_state.kind],
            [paper.objective, paper.horizon_s, paper.discretization.intervals, paper.initial_state.kind],
            'objective, horizon, intervals and initial state the page sends');
        eq(sent.load, paper.load, 'the load the page sends');
        await page.click('#submit');
        /* progress: iteration events arrive (the fatigue objective takes 100+ iterations) */
        await page.waitForFunction(() => window.myoshare.seen.length >= 5, null, { timeout: 60000 * SLOW });
        const iterText = await page.textContent('#p-iter');
        ok(/^\d+$/.test(iterText), `an iteration number is shown: ${iterText}`);
        /* a dropped connection is resumed from the last event seen */
        const seenBefore = await page.evaluate(() => window.myoshare.seen.length);
        const finishedEarly = await page.evaluate(() => {
            if (window.myoshare.drop === null || window.myoshare.finalSeen)
                return true;
            window.myoshare.drop();
            return false;
        });
        await waitState(page, /^done: /, 180);
        const seen = await page.evaluate(() => window.myoshare.seen);
        ok(seen.every((s, i) => i === 0 || s > seen[i - 1]), 'every event once, in order');
        if (!finishedEarly) {
            ok(await page.evaluate(() => window.myoshare.resumes) >= 1, 'the stream was resumed');
            const resumed = rec.requests.filter((r) => /\/events$/.test(r.url) && r.headers['last-event-id']);
            const from = resumed.length >= 1 ? Number(resumed[0].headers['last-event-id']) : -1;
            ok(seen.indexOf(from) >= seenBefore - 1,
                `the resumed stream asked from the last event seen: ${JSON.stringify(resumed.map((r) => r.headers['last-event-id']))}, seen ${seen[seenBefore - 1]}`);
        } else {
            console.log('the job finished before the stream could be dropped: resume not checked');
        }
        const a = await slotInfo(page, 'a');
        const fatigueId = a.job;
        const doc = await jobDoc(d, fatigueId, {});
        ok(doc !== null && doc.status === 'succeeded', `the job succeeded: ${doc && doc.status}`);
        const n = doc.result.muscles.length;
        /* excitation (one series per muscle), force (one per muscle), moment (moment, demand,
         * residual), then the fibres of each muscle (Ma, Mr, Mf) */
        eq(a.series, [n, n, 3].concat(Array(n).fill(3)), 'series per plot');
        eq(a.columns, a.series, 'series drawn per plot');
        ok(a.canvases.every((c) => c >= 1), 'every plot has a canvas');
        eq(a.rows, Array(a.series.length).fill(doc.result.time_s.length), 'samples per plot');
        const shown = await page.textContent('#slot-a .summary');
        ok(shown.indexOf(fatigueId) >= 0, 'the summary names the job');
        const timing = await page.evaluate(() => window.myoshare.timings);
        const firstPlotMs = timing.firstPlot - timing.resultArrived;
        const allPlotsMs = timing.plotsDone - timing.resultArrived;
        console.log(`result of ${doc.result.time_s.length - 1} intervals: first plot ` +
            `${firstPlotMs.toFixed(1)} ms after the result arrived, all ${a.series.length} plots ` +
            `${allPlotsMs.toFixed(1)} ms`);
        fs.writeFileSync(path.join(outdir, 'page-timings.json'), JSON.stringify({
            page_load_bytes: loadBytes, page_files: load, intervals: doc.result.time_s.length - 1,
            first_plot_ms: firstPlotMs, all_plots_ms: allPlotsMs }, null, 1) + '\n');
        ok(Number.isFinite(firstPlotMs) && firstPlotMs >= 0, 'the first plot was timed');
        await shot(page, 'fatigue');

        /* a second plan beside it: the activation objective, submitted from the keyboard */
        await page.selectOption('#objective_kind', 'activation');
        await page.focus('#horizon_s');
        await page.keyboard.press('Enter');
        await page.waitForFunction((id) => {
            const s = window.myoshare.slots.a;
            return s !== null && s.id !== id;
        }, fatigueId, { timeout: 120000 * SLOW });
        let b = await slotInfo(page, 'b');
        eq(b.job, fatigueId, 'the plan before moved to B');
        await page.click(`#jobs tr[data-job="${fatigueId}"] button:has-text("in B")`);
        await page.waitForFunction((id) => document.querySelector('#slot-b .slot-body').dataset.job === id, fatigueId);
        b = await slotInfo(page, 'b');
        eq(b.series, a.series, 'result B: the fatigue job, the same plots');
        const boxA = await page.locator('#slot-a').boundingBox();
        const boxB = await page.locator('#slot-b').boundingBox();
        ok(Math.abs(boxA.y - boxB.y) < 2 && boxB.x > boxA.x + boxA.width - 2,
            `A and B side by side at 1280x800: ${JSON.stringify([boxA, boxB])}`);
        const wide = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
        ok(wide <= 1, `no horizontal scrolling at 1280x800: ${wide} px`);
        await shot(page, 'side-by-side');

        /* reopen the finished job after a reload, from My jobs */
        await page.reload();
        await page.waitForSelector(`#jobs tr[data-job="${fatigueId}"]`);
        await page.click(`#jobs tr[data-job="${fatigueId}"] button:has-text("open in A")`);
        await page.waitForFunction((id) => document.querySelector('#slot-a .slot-body').dataset.job === id, fatigueId);
        eq((await slotInfo(page, 'a')).series, a.series, 'the reopened job is plotted again');
        /* its result as JSON */
        const [dl] = await Promise.all([page.waitForEvent('download'),
            page.click('#slot-a button:has-text("download JSON")')]);
        const file = await dl.path();
        const got = JSON.parse(fs.readFileSync(file, 'utf8'));
        eq(got.id, fatigueId, 'the downloaded JSON is the job');
        eq(got.result.time_s.length, doc.result.time_s.length, 'the downloaded result is whole');

        /* given fibre fractions: the table's Ma, Mr, Mf columns */
        await page.selectOption('#initial_kind', 'given');
        ok(await page.isVisible('#m-0-Ma') && !(await page.isVisible('#after_job')),
            'the Ma(0), Mr(0), Mf(0) columns appear for a given state');
        const fr = [[0.3, 0.6, 0.1], [0.2, 0.8, 0], [0.1, 0.85, 0.05]];
        for (const [i, [ma, mr, mf]] of fr.entries()) {
            await page.fill(`#m-${i}-Ma`, String(ma));
            await page.fill(`#m-${i}-Mr`, String(mr));
            await page.fill(`#m-${i}-Mf`, String(mf));
        }
        await page.fill('#ramp_s', '0.5');
        eq((await pageRequest(page)).initial_state, { kind: 'given', ramp_s: 0.5,
            Ma: fr.map((x) => x[0]), Mr: fr.map((x) => x[1]), Mf: fr.map((x) => x[2]) },
        'the given state the page sends');
        /* the next plan where the fatigue job ended (after_job), solved */
        await page.selectOption('#initial_kind', 'after_job');
        await page.selectOption('#after_job', fatigueId);
        await page.selectOption('#objective_kind', 'activation');
        await page.fill('#horizon_s', '5');
        await openDetails(page);
        await page.fill('#intervals', '50');
        eq((await pageRequest(page)).initial_state, { kind: 'after_job', job: fatigueId },
            'the after_job state the page sends');
        await page.click('#submit');
        await page.waitForFunction((id) => {
            const s = window.myoshare.slots.a;
            return s !== null && s.id !== id;
        }, fatigueId, { timeout: 120000 * SLOW });
        const next = await jobDoc(d, (await slotInfo(page, 'a')).job, {});
        const ended = doc.result.muscles.map((m) => m.fatigued[m.fatigued.length - 1]);
        const began = next.result.muscles.map((m) => m.fatigued[0]);
        ok(began.every((v, i) => Math.abs(v - ended[i]) < 1e-6),
            `the next plan starts where the fatigue job ended: Mf ${JSON.stringify(began)} vs ${JSON.stringify(ended)}`);

        /* cancel a running job */
        const long = JSON.parse(fs.readFileSync(path.join(root, 'api/examples/cancel/fine-grid-fatigue.json'), 'utf8'));
        await fillPlan(page, long);
        await page.click('#submit');
        await page.waitForFunction(() => /solving/.test(document.getElementById('state').textContent) &&
            Number(document.getElementById('p-events').textContent) >= 3, null, { timeout: 60000 * SLOW });
        await page.click('#cancel');
        await waitState(page, /^cancelled$/, 60);
        const longId = await page.evaluate(() => document.querySelector('#jobs tbody tr').dataset.job);
        const ldoc = await jobDoc(d, longId, {});
        eq(ldoc && ldoc.status, 'cancelled', 'the daemon cancelled the job');
        eq(await page.textContent(`#jobs tr[data-job="${longId}"] .job-status`), 'cancelled',
            'My jobs shows it cancelled');

        /* an invalid muscle: the daemon's 422 shown at that field */
        await page.selectOption('#preset', 'elbow-flexors');
        await page.fill('#m-1-f0max_n', '-5');
        rec.allowed.push(/status of 422/);
        await page.click('#submit');
        await page.waitForFunction(() => document.getElementById('m-1-f0max_n').getAttribute('aria-invalid') === 'true');
        const msg = await page.textContent('#m-1-f0max_n-error');
        ok(/must be/.test(msg), `the error is shown at the field: ${msg}`);
        ok(await page.evaluate(() => document.activeElement.id) === 'm-1-f0max_n', 'the field has the focus');
        const described = await page.getAttribute('#m-1-f0max_n', 'aria-describedby');
        ok((described || '').split(' ').indexOf('m-1-f0max_n-error') >= 0, 'the field is described by its error');
        ok(/\/muscles\/1\/f0max_n/.test(await page.textContent('#summary')), 'the summary names the pointer');
        await shot(page, 'invalid-muscle');

        /* a tablet-sized window: nothing wider than the window */
        await page.setViewportSize({ width: 820, height: 1180 });
        await page.click(`#jobs tr[data-job="${fatigueId}"] button:has-text("open in A")`);
        await page.waitForTimeout(300);
        const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
        ok(overflow <= 1, `no horizontal scrolling at 820x1180: ${overflow} px`);
        await shot(page, 'tablet');

        ok(rec.requests.every((r) => r.url.startsWith(d.url + '/') || r.url.startsWith('blob:')),
            'no request leaves the daemon\'s origin: ' +
            JSON.stringify(rec.requests.filter((r) => !r.url.startsWith(d.url)).map((r) => r.url)));
        eq(rec.errors, [], 'console errors');
    } finally {
        await page.context().close();
        await finish(d);
    }
}

/* ------------------------------------------------------------------ group token */

const TOKEN = 'page-test-3c1f9a7e5b20d846';
const TOKEN2 = 'page-test-other-51d0e7a9c3b2';

async function groupToken(browser) {
    const tmp = mkdtemp('myoshare-token-');
    const tokens = path.join(tmp, 'tokens');
    fs.writeFileSync(tokens, TOKEN + '\n' + TOKEN2 + '\n', { mode: 0o600 });
    const d = await startDaemon(['--auth-tokens', tokens]);
    const { page, rec } = await openPage(browser, null);
    try {
        rec.allowed.push(/status of 401/);
        await page.goto(d.url + '/');
        /* the page itself needs no token: it asks for one */
        await page.waitForFunction(() => /needs an access token/.test(document.getElementById('token-error').textContent));
        eq(await page.getAttribute('#token', 'aria-invalid'), 'true', 'the token field is marked');
        /* a wrong token */
        await page.fill('#token', 'not-a-token');
        await page.press('#token', 'Tab');
        await page.waitForFunction(() => /does not know this token/.test(document.getElementById('token-error').textContent));
        /* the right one: the presets load, a plan is solved */
        await page.fill('#token', TOKEN);
        await page.press('#token', 'Tab');
        await page.waitForFunction(() => document.getElementById('m-0-name') !== null);
        eq(await page.textContent('#token-error'), '', 'no token error once it is right');
        await fillPlan(page, { preset: 'elbow-flexors', objective: { kind: 'activation' }, horizon_s: 5,
            discretization: { intervals: 50 } });
        await page.click('#submit');
        await waitState(page, /^done: /, 120);
        const a = await slotInfo(page, 'a');
        eq(a.series, [3, 3, 3, 3, 3, 3], 'series per plot (with a token)');
        const auth = rec.requests.filter((r) => /\/v1\//.test(r.url));
        ok(auth.length > 0 && auth.filter((r) => r.headers.authorization === `Bearer ${TOKEN}`).length >= 3,
            'the API requests carry the token (submit, events, presets)');
        ok(rec.requests.filter((r) => /\/events$/.test(r.url)).every((r) => r.headers.authorization === `Bearer ${TOKEN}`),
            'the event stream is fetched with the Authorization header');
        eq(await jobDoc(d, a.job, {}), null, 'the job is not readable without the token');
        ok((await jobDoc(d, a.job, { Authorization: `Bearer ${TOKEN}` })) !== null, '... and is with it');
        /* kept for the tab: after a reload it is still there ... */
        await page.reload();
        eq(await page.inputValue('#token'), TOKEN, 'the token survives a reload of the tab');
        eq(await page.evaluate(() => localStorage.getItem('myoshare.token')), null,
            'the token is not in localStorage');
        await shot(page, 'with-token');
        /* ... but another tab does not have it */
        const other = await page.context().newPage();
        await other.goto(d.url + '/');
        eq(await other.inputValue('#token'), '', 'another tab does not have the token');
        await other.close();
        /* another browser (no localStorage of this one): My jobs comes from GET /v1/jobs, the
         * token's own jobs; another token's list does not have them */
        for (const [tok, want] of [[TOKEN, [a.job]], [TOKEN2, []]]) {
            const fresh = await openPage(browser, d.url + '/');
            fresh.rec.allowed.push(/status of 401/);
            await fresh.page.fill('#token', tok);
            await fresh.page.press('#token', 'Tab');
            await fresh.page.waitForFunction(() => document.getElementById('m-0-name') !== null);
            await fresh.page.waitForFunction(() => window.myoshare.listed > 0);
            const rows = await fresh.page.evaluate(() => Array.from(
                document.querySelectorAll('#jobs tbody tr')).map((tr) => tr.dataset.job));
            eq(rows, want, `My jobs of ${tok === TOKEN ? 'the token' : 'another token'} in another browser`);
            if (tok === TOKEN) {
                await fresh.page.click(`#jobs tr[data-job="${a.job}"] button:has-text("open in A")`);
                await fresh.page.waitForFunction((id) => document.querySelector('#slot-a .slot-body').dataset.job === id, a.job);
                eq((await slotInfo(fresh.page, 'a')).series, a.series, 'reopened in another browser');
            }
            eq(fresh.rec.errors, [], 'console errors (another browser)');
            await fresh.context.close();
        }
        eq(rec.errors, [], 'console errors');
    } finally {
        await page.context().close();
        await finish(d);
    }
}

/* ------------------------------------------------------------------ group cors */

/* A front-end of another origin: a page and its script, served by this test on 127.0.0.1. */
function frontEnd() {
    const html = '<!DOCTYPE html><html><head><title>other front-end</title></head><body>other front-end</body></html>';
    return new Promise((resolve) => {
        const srv = http.createServer((req, res) => {
            res.writeHead(200, { 'Content-Type': 'text/html' });
            res.end(html);
        });
        srv.listen(0, '127.0.0.1', () => resolve({ srv, origin: `http://127.0.0.1:${srv.address().port}` }));
    });
}

/* Runs in the front-end's page: submit, stream (resuming with Last-Event-ID), read, cancel. */
async function crossOrigin(api, token, job) {
    const out = {};
    const auth = { Authorization: 'Bearer ' + token };
    try {
        const r = await fetch(api + '/v1/jobs', { method: 'POST',
            headers: Object.assign({ 'Content-Type': 'application/json', 'Idempotency-Key': 'cors-1' }, auth),
            body: JSON.stringify(job) });
        out.submit = r.status;
        out.location = r.headers.get('Location');
        const id = (await r.json()).id;
        out.id = id;
        /* the stream, cut after its second event and resumed from there */
        const seen = [];
        for (let pass = 0; pass < 2; pass++) {
            const h = Object.assign({}, auth);
            if (seen.length > 0)
                h['Last-Event-ID'] = String(seen[seen.length - 1]);
            const ctl = new AbortController();
            const s = await fetch(api + '/v1/jobs/' + id + '/events', { headers: h, signal: ctl.signal });
            out['stream' + pass] = s.status;
            const reader = s.body.getReader();
            const dec = new TextDecoder();
            let buf = '';
            let final = false;
            try {
                while (!final) {
                    const c = await reader.read();
                    if (c.done)
                        break;
                    buf += dec.decode(c.value, { stream: true });
                    let k;
                    while ((k = buf.indexOf('\n')) >= 0) {
                        const ev = JSON.parse(buf.slice(0, k));
                        buf = buf.slice(k + 1);
                        if (ev.seq === undefined)
                            continue;
                        seen.push(ev.seq);
                        if (['result', 'failed', 'cancelled'].indexOf(ev.type) >= 0)
                            final = true;
                        if (pass === 0 && seen.length === 2) {
                            ctl.abort();
                            final = true;
                            break;
                        }
                    }
                }
            } catch (e) {
                if (pass !== 0)
                    throw e;
            }
        }
        out.seen = seen;
        const g = await fetch(api + '/v1/jobs/' + id, { headers: auth });
        const doc = await g.json();
        out.status = doc.status;
        out.samples = doc.result ? doc.result.time_s.length : 0;
        const del = await fetch(api + '/v1/jobs/' + id, { method: 'DELETE', headers: auth });
        out.cancel = del.status;
    } catch (e) {
        out.error = e.name + ': ' + e.message;
    }
    return out;
}

async function groupCors(browser) {
    const allowed = await frontEnd();
    const refused = await frontEnd();
    const tmp = mkdtemp('myoshare-cors-');
    const tokens = path.join(tmp, 'tokens');
    fs.writeFileSync(tokens, TOKEN + '\n', { mode: 0o600 });
    const d = await startDaemon(['--auth-tokens', tokens, '--cors-origin', allowed.origin]);
    const job = { preset: 'elbow-flexors', objective: { kind: 'activation' }, horizon_s: 5,
        discretization: { intervals: 50 } };
    const ctxs = [];
    try {
        const one = await openPage(browser, allowed.origin + '/');
        ctxs.push(one.context);
        one.rec.allowed.push(/status of 409/); /* the DELETE of a finished job */
        const out = await one.page.evaluate(`(${crossOrigin.toString()})(${JSON.stringify(d.url)}, ${JSON.stringify(TOKEN)}, ${JSON.stringify(job)})`);
        console.log('allowed origin:', JSON.stringify(Object.assign({}, out, { seen: (out.seen || []).length })));
        eq(out.error, undefined, 'no error from the allowed origin');
        eq(out.submit, 202, 'submit from the allowed origin');
        ok(/^\/v1\/jobs\/[0-9a-f]{32}$/.test(out.location || ''), `Location is readable: ${out.location}`);
        eq([out.stream0, out.stream1], [200, 200], 'the stream and its resumption');
        const seen = out.seen || [];
        ok(seen.length >= 4 && seen.every((s, i) => i === 0 || s > seen[i - 1]),
            `events in order, none twice across the resumption: ${JSON.stringify(seen)}`);
        eq(out.status, 'succeeded', 'the job read from the allowed origin');
        eq(out.samples, 51, 'its result');
        eq(out.cancel, 409, 'DELETE (preflighted) answered: the job had finished');

        const two = await openPage(browser, refused.origin + '/');
        ctxs.push(two.context);
        two.rec.allowed.push(/CORS policy|Failed to load resource|net::ERR_FAILED/);
        const bad = await two.page.evaluate(`(${crossOrigin.toString()})(${JSON.stringify(d.url)}, ${JSON.stringify(TOKEN)}, ${JSON.stringify(job)})`);
        console.log('other origin:', JSON.stringify(bad));
        ok(/TypeError/.test(bad.error || ''), `the browser refuses the other origin: ${bad.error}`);
        eq(bad.submit, undefined, 'no answer reaches the other origin');
        await sleep(300);
        const queued = d.logText().split('\n').filter((l) => /"msg":"job queued"/.test(l)).length;
        eq(queued, 1, 'only the allowed origin\'s job reached the daemon');
        const pre = d.logText().split('\n').filter((l) => /"method":"OPTIONS"/.test(l));
        /* the other origin's preflight is answered as any OPTIONS without a token: 401 */
        ok(pre.some((l) => /"status":204/.test(l)) && pre.some((l) => /"status":401/.test(l)),
            'preflights: 204 for the allowed origin, 401 (no CORS headers) for the other');
        eq(one.rec.errors, [], 'console errors (allowed origin)');
        eq(two.rec.errors, [], 'console errors (other origin, but the refusals)');
    } finally {
        for (const c of ctxs)
            await c.close();
        allowed.srv.close();
        refused.srv.close();
        await finish(d);
    }
}

/* ------------------------------------------------------------------ main */

const GROUPS = { page: groupPage, token: groupToken, cors: groupCors };

(async () => {
    if (!(group in GROUPS)) {
        console.error(`unknown group ${group}: ${Object.keys(GROUPS).join(', ')}`);
        process.exit(99);
    }
    let browser = null;
    try {
        browser = await launch();
        await GROUPS[group](browser);
    } catch (e) {
        console.log(e && e.stack ? e.stack : String(e));
        ok(false, `exception: ${e}`);
    } finally {
        if (browser !== null)
            await browser.close();
    }
    for (const t of tmpdirs) {
        if (failed === 0)
            fs.rmSync(t, { recursive: true, force: true });
        else
            console.log(`kept ${t}`);
    }
    console.log(`${passed} passed, ${failed} failed`);
    process.exit(failed === 0 ? 0 : 1);
})();
