/* src/http/page/app.js — the planning page of myoshared (issue #20).
 *
 * DESIGN: one script, no framework, no build step. It talks only to its own origin: the API
 * of the daemon that served it (api/openapi.yaml). The form is read into a request document
 * and sent as it is: the daemon validates it, and its problem+json answer is shown next to
 * the field each error's JSON pointer names (every control carries its pointer in
 * data-pointer). Progress comes over fetch streaming of GET /v1/jobs/{id}/events (NDJSON),
 * which, unlike EventSource, can send the Authorization header; a dropped connection is
 * resumed with Last-Event-ID from the last event seen. Results are drawn with dygraphs
 * (Debian's libjs-dygraphs, served by the daemon from --asset-dir). The token lives in
 * sessionStorage (this tab only). "My jobs" is GET /v1/jobs (the token's own jobs); what
 * each was (objective, horizon, muscles) is remembered in localStorage for the jobs submitted
 * from this browser. Nothing here may set inline styles through HTML (the page's
 * Content-Security-Policy forbids them): legends are built as DOM nodes.
 */
'use strict';

(function () {
    const $ = (id) => document.getElementById(id);
    const JOBS_KEY = 'myoshare.jobs';
    const TOKEN_KEY = 'myoshare.token';
    const FINAL = ['result', 'failed', 'cancelled'];
    const COLORS = ['#1f5fa8', '#c0392b', '#2e8b57', '#8e44ad', '#d35400', '#16a085', '#7f8c8d',
        '#b8860b'];

    /* what the browser test reads (tests/browser/page.test.js) */
    const myo = window.myoshare = {
        timings: {},        /* resultArrived, firstPlot, plotsDone: performance.now() values */
        seen: [],           /* seq of every event received, in order */
        resumes: 0,         /* reconnections after a dropped stream */
        finalSeen: false,   /* the followed job's final event has arrived */
        drop: null,         /* drops the current event stream's connection (to test resuming) */
        presets: [],
        slots: { a: null, b: null },
        listed: 0,          /* times "My jobs" was read from GET /v1/jobs */
    };

    /* ---------------------------------------------------------------- API */

    function token() {
        return $('token').value.trim();
    }

    function headers(extra) {
        const h = Object.assign({}, extra || {});
        const t = token();
        if (t !== '')
            h.Authorization = 'Bearer ' + t;
        return h;
    }

    /* One request: {status, ok, doc (parsed JSON or null), type, res} */
    async function api(method, path, body, extra) {
        const init = { method: method, headers: headers(extra), cache: 'no-store' };
        if (body !== undefined) {
            init.headers['Content-Type'] = 'application/json';
            init.body = JSON.stringify(body);
        }
        let res;
        try {
            res = await fetch(path, init);
        } catch (e) {
            return { status: 0, ok: false, doc: { title: 'the server cannot be reached', detail: String(e) } };
        }
        const type = res.headers.get('Content-Type') || '';
        let doc = null;
        if (type.indexOf('json') >= 0) {
            try {
                doc = await res.json();
            } catch (e) {
                doc = null;
            }
        }
        return { status: res.status, ok: res.ok, doc: doc, type: type, res: res };
    }

    /* ---------------------------------------------------------------- notices and errors */

    function notice(text) {
        const n = $('notice');
        n.textContent = text || '';
        n.hidden = !text;
    }

    function setState(text) {
        $('state').textContent = text;
    }

    function clearErrors() {
        for (const el of document.querySelectorAll('[aria-invalid="true"]'))
            el.removeAttribute('aria-invalid');
        for (const el of document.querySelectorAll('.field-error'))
            el.textContent = '';
        $('summary').hidden = true;
        $('summary').textContent = '';
    }

    /* The control whose data-pointer is the longest prefix of pointer (by whole segments). */
    function fieldFor(pointer) {
        let best = null;
        let bestLen = -1;
        for (const el of document.querySelectorAll('[data-pointer]')) {
            const p = el.getAttribute('data-pointer');
            if ((pointer === p || pointer.startsWith(p + '/')) && p.length > bestLen) {
                best = el;
                bestLen = p.length;
            }
        }
        return best;
    }

    /* The error text holder next to a control (made on first use). */
    function errorSlot(el) {
        const id = (el.id || 'field') + '-error';
        let span = document.getElementById(id);
        if (span === null) {
            span = document.createElement('span');
            span.id = id;
            span.className = 'field-error';
            el.insertAdjacentElement('afterend', span);
        }
        const described = (el.getAttribute('aria-describedby') || '').split(' ');
        if (described.indexOf(id) < 0)
            el.setAttribute('aria-describedby', described.concat([id]).join(' ').trim());
        return span;
    }

    /* A problem document (RFC 9457): its detail in the summary, each error at its field. */
    function showProblem(r, what) {
        clearErrors();
        const doc = r.doc || {};
        if (r.status === 401) {
            $('token-error').textContent = token() === ''
                ? 'this server needs an access token: type it here'
                : 'the server does not know this token';
            $('token').setAttribute('aria-invalid', 'true');
            $('token').focus();
            return;
        }
        const s = $('summary');
        const head = document.createElement('p');
        head.textContent = what + ': ' + (doc.detail || doc.title || ('HTTP ' + r.status));
        s.appendChild(head);
        const list = document.createElement('ul');
        let first = null;
        for (const e of Array.isArray(doc.errors) ? doc.errors : []) {
            const li = document.createElement('li');
            const el = typeof e.pointer === 'string' ? fieldFor(e.pointer) : null;
            li.textContent = (e.pointer ? e.pointer + ': ' : '') + e.message;
            list.appendChild(li);
            if (el === null)
                continue;
            if (el.closest('.model') !== null)
                showModel(true);
            const span = errorSlot(el);
            span.textContent = span.textContent ? span.textContent + '; ' + e.message : e.message;
            el.setAttribute('aria-invalid', 'true');
            first = first || el;
        }
        if (list.children.length > 0)
            s.appendChild(list);
        s.hidden = false;
        const details = first !== null ? first.closest('details') : null;
        if (details !== null)
            details.open = true;
        (first || s).focus();
    }

    /* ---------------------------------------------------------------- the muscle table */

    /* [key, header text, pointer below /muscles/N (or a function of N), class] */
    const COLUMNS = [
        ['name', 'name', '/name', ''],
        ['f0max_n', 'F0max [N]', '/f0max_n', ''],
        ['moment_arm_m', 'moment arm [m]', '/moment_arm_m', ''],
        ['order', 'recruitment', '/recruitment/order', ''],
        ['max_excitation', 'max excitation', '/max_excitation', ''],
        ['a', 'A', '/recruitment/a', 'model'],
        ['b', 'B', '/recruitment/b', 'model'],
        ['kf', 'kf', '/fatigue/kf', 'model'],
        ['kr', 'kr', '/fatigue/kr', 'model'],
        ['ld', 'Ld', '/fatigue/ld', 'model'],
        ['lr', 'Lr', '/fatigue/lr', 'model'],
        ['fibre_length_norm', 'fibre length', '/fibre_length_norm', 'model'],
        ['fibre_velocity_norm', 'fibre velocity', '/fibre_velocity_norm', 'model'],
        ['Ma', 'Ma(0)', (i) => '/initial_state/Ma/' + i, 'given'],
        ['Mr', 'Mr(0)', (i) => '/initial_state/Mr/' + i, 'given'],
        ['Mf', 'Mf(0)', (i) => '/initial_state/Mf/' + i, 'given'],
    ];

    /* A moment arm is a number [m] or a function of the elbow angle (the preset's are:
     * docs/model.md, "Moment arms and posture"); the cell shows a function as its JSON, and
     * the request carries it back as given. */
    function armText(v) {
        return v !== null && typeof v === 'object' ? JSON.stringify(v) : v;
    }

    function arm(text) {
        const t = String(text).trim();
        if (!t.startsWith('{'))
            return num(t);
        try {
            return JSON.parse(t);
        } catch (e) {
            return t; /* the service answers 422 at the cell's pointer */
        }
    }

    function muscleRow(m) {
        const f = m.fatigue || {};
        const rc = m.recruitment || {};
        return {
            name: m.name, f0max_n: m.f0max_n, moment_arm_m: armText(m.moment_arm_m),
            order: rc.order || 'normal', max_excitation: m.max_excitation, a: rc.a, b: rc.b,
            kf: f.kf, kr: f.kr, ld: f.ld, lr: f.lr, fibre_length_norm: m.fibre_length_norm,
            fibre_velocity_norm: m.fibre_velocity_norm, Ma: '', Mr: '', Mf: '',
        };
    }

    function readRows() {
        const rows = [];
        for (const tr of $('muscles').tBodies[0].rows) {
            const row = {};
            for (const [key] of COLUMNS)
                row[key] = tr.querySelector('[data-key="' + key + '"]').value;
            rows.push(row);
        }
        return rows;
    }

    function renderMuscles(rows) {
        const body = $('muscles').tBodies[0];
        body.textContent = '';
        rows.forEach((row, i) => {
            const tr = document.createElement('tr');
            for (const [key, text, ptr, cls] of COLUMNS) {
                const td = document.createElement('td');
                if (cls)
                    td.className = cls;
                let input;
                if (key === 'order') {
                    input = document.createElement('select');
                    for (const v of ['normal', 'reverse']) {
                        const o = document.createElement('option');
                        o.value = v;
                        o.textContent = v === 'normal' ? 'normal' : 'reverse (FES)';
                        input.appendChild(o);
                    }
                } else {
                    input = document.createElement('input');
                    input.type = 'text';
                    input.inputMode = key === 'name' || key === 'moment_arm_m' ? 'text' : 'decimal';
                    if (key === 'moment_arm_m')
                        input.title = 'a number [m], or a function of the elbow angle as JSON ' +
                            '{"coefficients_m": [...], "angle_unit", "origin", "range"}';
                    input.spellcheck = false;
                }
                input.id = 'm-' + i + '-' + key;
                input.dataset.key = key;
                input.dataset.pointer = '/muscles/' + i + (typeof ptr === 'function' ? '' : ptr);
                if (typeof ptr === 'function')
                    input.dataset.pointer = ptr(i);
                input.value = row[key] === undefined || row[key] === null ? '' : String(row[key]);
                input.setAttribute('aria-label', text + ' of muscle ' + (i + 1));
                td.appendChild(input);
                tr.appendChild(td);
            }
            const td = document.createElement('td');
            const rm = document.createElement('button');
            rm.type = 'button';
            rm.textContent = '×';
            rm.className = 'remove';
            rm.setAttribute('aria-label', 'remove muscle ' + (i + 1));
            rm.addEventListener('click', () => {
                const all = readRows();
                all.splice(i, 1);
                renderMuscles(all);
                $('preset').value = '';
            });
            td.appendChild(rm);
            tr.appendChild(td);
            body.appendChild(tr);
        });
    }

    function showModel(on) {
        $('show-model').checked = on;
        $('muscles').classList.toggle('show-model', on);
    }

    function applyPreset(name) {
        const p = myo.presets.find((x) => x.name === name);
        if (p === undefined)
            return;
        renderMuscles(p.muscles.map(muscleRow));
        $('preset-source').textContent = p.description + ' (' + p.source + ')';
        const load = p.load || {};
        for (const k of ['weight_n', 'com_distance_m', 'inertia_kgm2', 'elbow_angle_deg'])
            $(k).value = load[k] === undefined ? '' : String(load[k]);
    }

    async function loadPresets() {
        const r = await api('GET', '/v1/presets');
        if (!r.ok) {
            showProblem(r, 'the presets could not be read');
            return false;
        }
        clearErrors();
        myo.presets = (r.doc && r.doc.presets) || [];
        const sel = $('preset');
        sel.textContent = '';
        for (const p of myo.presets) {
            const o = document.createElement('option');
            o.value = p.name;
            o.textContent = 'preset ' + p.name;
            sel.appendChild(o);
        }
        const custom = document.createElement('option');
        custom.value = '';
        custom.textContent = 'my own muscles (edit the table)';
        sel.appendChild(custom);
        if ($('muscles').tBodies[0].rows.length === 0 && myo.presets.length > 0) {
            sel.value = myo.presets[0].name;
            applyPreset(sel.value);
        } else {
            sel.value = '';
        }
        return true;
    }

    /* ---------------------------------------------------------------- the request */

    /* A number typed in a field: as a number when it is one, else the text itself (the
     * daemon then names the field in its 422); undefined for an empty field (the default). */
    function num(text) {
        const t = String(text).trim();
        if (t === '')
            return undefined;
        const v = Number(t);
        return Number.isFinite(v) ? v : t;
    }

    function prune(o) {
        for (const k of Object.keys(o)) {
            if (o[k] === undefined)
                delete o[k];
            else if (o[k] !== null && typeof o[k] === 'object' && !Array.isArray(o[k])) {
                prune(o[k]);
                if (Object.keys(o[k]).length === 0)
                    delete o[k];
            }
        }
        return o;
    }

    function buildRequest() {
        const rows = readRows();
        const kind = $('initial_kind').value;
        const req = {
            muscles: rows.map((r) => ({
                name: r.name.trim(),
                f0max_n: num(r.f0max_n),
                moment_arm_m: arm(r.moment_arm_m),
                max_excitation: num(r.max_excitation),
                fibre_length_norm: num(r.fibre_length_norm),
                fibre_velocity_norm: num(r.fibre_velocity_norm),
                fatigue: { kf: num(r.kf), kr: num(r.kr), ld: num(r.ld), lr: num(r.lr) },
                recruitment: { order: r.order, a: num(r.a), b: num(r.b) },
            })),
            load: {
                weight_n: num($('weight_n').value),
                com_distance_m: num($('com_distance_m').value),
                inertia_kgm2: num($('inertia_kgm2').value),
                elbow_angle_deg: num($('elbow_angle_deg').value),
            },
            objective: {
                kind: $('objective_kind').value,
                exponent: Number($('exponent').value),
                regularization: num($('regularization').value),
            },
            horizon_s: num($('horizon_s').value),
            discretization: {
                method: $('method').value,
                intervals: num($('intervals').value),
            },
            initial_state: { kind: kind },
            output: { sample_interval_s: num($('sample_interval_s').value) },
            solver: {
                tolerance: num($('tolerance').value),
                max_iterations: num($('max_iterations').value),
                time_limit_s: num($('time_limit_s').value),
                moment_band: num($('moment_band').value),
                linear_solver: $('linear_solver').value || undefined,
            },
        };
        if (req.discretization.method === 'fourier') {
            req.discretization.order = num($('order').value);
            req.discretization.omega0_rad_s = num($('omega0_rad_s').value);
        }
        if (kind === 'rest' || kind === 'given')
            req.initial_state.ramp_s = num($('ramp_s').value);
        if (kind === 'given') {
            req.initial_state.Ma = rows.map((r) => num(r.Ma));
            req.initial_state.Mr = rows.map((r) => num(r.Mr));
            req.initial_state.Mf = rows.map((r) => num(r.Mf));
        }
        if (kind === 'after_job')
            req.initial_state.job = $('after_job').value;
        return prune(req);
    }

    function updateVisibility() {
        const kind = $('initial_kind').value;
        $('ramp-field').hidden = !(kind === 'rest' || kind === 'given');
        $('after-field').hidden = kind !== 'after_job';
        $('muscles').classList.toggle('show-given', kind === 'given');
        for (const el of document.querySelectorAll('.field.fourier'))
            el.hidden = $('method').value !== 'fourier';
    }

    /* ---------------------------------------------------------------- my jobs */

    function loadJobs() {
        try {
            const list = JSON.parse(localStorage.getItem(JOBS_KEY) || '[]');
            return Array.isArray(list) ? list : [];
        } catch (e) {
            return [];
        }
    }

    function saveJobs(list) {
        localStorage.setItem(JOBS_KEY, JSON.stringify(list.slice(0, 50)));
    }

    let serverJobs = null; /* GET /v1/jobs, once read: the token's own jobs */

    function noteJob(id, fields) {
        const list = loadJobs();
        let j = list.find((x) => x.id === id);
        if (j === undefined) {
            j = { id: id, at: new Date().toISOString() };
            list.unshift(j);
        }
        Object.assign(j, fields);
        saveJobs(list);
        if (serverJobs !== null) {
            let s = serverJobs.find((x) => x.id === id);
            if (s === undefined && fields.status !== 'not found') {
                s = { id: id, created_at: j.at };
                serverJobs.unshift(s);
            }
            if (s !== undefined && fields.status)
                s.status = fields.status;
        }
        renderJobs();
    }

    async function refreshJobs() {
        const r = await api('GET', '/v1/jobs?limit=50');
        if (r.ok && r.doc && Array.isArray(r.doc.jobs)) {
            serverJobs = r.doc.jobs;
            renderJobs();
            myo.listed++;
        }
    }

    /* The rows of "My jobs": the server's list with what this browser remembers of each. */
    function jobRows() {
        const local = loadJobs();
        if (serverJobs === null)
            return local;
        return serverJobs.map((s) => {
            const l = local.find((x) => x.id === s.id) || {};
            return { id: s.id, at: s.created_at || l.at, status: s.status, label: l.label || '' };
        });
    }

    function actionButton(text, label, fn) {
        const b = document.createElement('button');
        b.type = 'button';
        b.textContent = text;
        b.setAttribute('aria-label', label);
        b.addEventListener('click', fn);
        return b;
    }

    function renderJobs() {
        const list = jobRows();
        const body = $('jobs').tBodies[0];
        body.textContent = '';
        const after = $('after_job');
        const chosen = after.value;
        after.textContent = '';
        for (const j of list) {
            const tr = document.createElement('tr');
            tr.dataset.job = j.id;
            const when = document.createElement('td');
            when.textContent = new Date(j.at).toLocaleString();
            when.title = j.id;
            const what = document.createElement('td');
            what.textContent = j.label || '';
            const st = document.createElement('td');
            st.className = 'job-status';
            st.textContent = j.status || '';
            const act = document.createElement('td');
            const name = 'job of ' + when.textContent;
            act.appendChild(actionButton('open in A', 'open ' + name + ' in A', () => openJob(j.id, 'a')));
            act.appendChild(actionButton('in B', 'open ' + name + ' in B', () => openJob(j.id, 'b')));
            act.appendChild(actionButton('JSON', 'download the result of ' + name + ' as JSON', () => download(j.id, 'json')));
            act.appendChild(actionButton('CSV', 'download the result of ' + name + ' as CSV', () => download(j.id, 'csv')));
            tr.append(when, what, st, act);
            body.appendChild(tr);
            if (j.status === 'succeeded' || j.status === 'failed' || j.status === 'cancelled') {
                const o = document.createElement('option');
                o.value = j.id;
                o.textContent = when.textContent + ': ' + (j.label || j.id);
                after.appendChild(o);
            }
        }
        if (chosen)
            after.value = chosen;
    }

    async function openJob(id, slot) {
        notice('');
        const r = await api('GET', '/v1/jobs/' + id);
        if (!r.ok) {
            if (r.status === 404) {
                notice('job ' + id + ' is not known to the server (deleted by retention, or another token\'s)');
                noteJob(id, { status: 'not found' });
            } else {
                showProblem(r, 'the job could not be read');
            }
            return;
        }
        noteJob(id, { status: r.doc.status });
        if (r.doc.result) {
            showResult(slot, r.doc, r.doc.result);
        } else if (r.doc.status === 'queued' || r.doc.status === 'running') {
            follow(id);
        } else {
            notice('job ' + id + ' ' + r.doc.status + ' without a result' +
                (r.doc.error ? ': ' + r.doc.error.message : ''));
        }
    }

    async function download(id, format) {
        const extra = format === 'csv' ? { Accept: 'text/csv' } : {};
        const r = await fetch('/v1/jobs/' + id, { headers: headers(extra), cache: 'no-store' })
            .catch(() => null);
        if (r === null || !r.ok) {
            notice('the job could not be read' + (r ? ' (HTTP ' + r.status + ')' : ''));
            return;
        }
        const type = r.headers.get('Content-Type') || '';
        if (format === 'csv' && type.indexOf('text/csv') !== 0) {
            notice('this server offers no CSV yet: download the JSON, which holds everything');
            return;
        }
        const blob = await r.blob();
        const a = document.createElement('a');
        a.href = URL.createObjectURL(blob);
        a.download = 'myoshare-' + id + '.' + format;
        document.body.appendChild(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    }

    /* ---------------------------------------------------------------- submit, follow, cancel */

    let current = null; /* the job being followed: {id, lastSeq, stopped, conn} */
    let lineAt = 0;     /* when the last event line was complete */

    async function submit(ev) {
        ev.preventDefault();
        clearErrors();
        notice('');
        const req = buildRequest();
        const key = Array.from(crypto.getRandomValues(new Uint8Array(12)),
            (b) => b.toString(16).padStart(2, '0')).join('');
        $('submit').disabled = true;
        setState('submitting');
        const r = await api('POST', '/v1/jobs', req, { 'Idempotency-Key': key });
        $('submit').disabled = false;
        if (r.status !== 202 && r.status !== 200) {
            setState('');
            showProblem(r, 'the plan was not accepted');
            return;
        }
        const id = r.doc.id;
        noteJob(id, {
            status: r.doc.status, label: req.objective.kind + ', ' + req.horizon_s + ' s, ' +
                req.muscles.map((m) => m.name).join(' '),
        });
        follow(id);
    }

    function stopFollowing() {
        if (current !== null) {
            current.stopped = true;
            if (current.conn)
                current.conn.abort();
        }
        current = null;
    }

    /* Streams the job's events; resumes after a dropped connection from the last seq seen. */
    async function follow(id) {
        stopFollowing();
        const me = { id: id, lastSeq: 0, stopped: false, conn: null, iterations: [] };
        current = me;
        myo.seen = [];
        myo.finalSeen = false;
        $('progress').hidden = false;
        $('cancel').disabled = false;
        for (const k of ['p-iter', 'p-obj', 'p-inf'])
            $(k).textContent = '-';
        $('p-events').textContent = '0';
        setState('queued');
        progressPlot([]);
        let failures = 0;
        while (!me.stopped) {
            me.conn = new AbortController();
            myo.drop = () => me.conn.abort();
            const h = headers({ Accept: 'application/x-ndjson' });
            if (me.lastSeq > 0)
                h['Last-Event-ID'] = String(me.lastSeq);
            let ended = false;
            try {
                const res = await fetch('/v1/jobs/' + id + '/events',
                    { headers: h, signal: me.conn.signal, cache: 'no-store' });
                if (!res.ok) {
                    let doc = null;
                    try {
                        doc = await res.json();
                    } catch (e) {
                        doc = null;
                    }
                    if (res.status === 429 || res.status === 503) {
                        throw new Error('busy');
                    }
                    showProblem({ status: res.status, doc: doc }, 'the progress could not be followed');
                    break;
                }
                const reader = res.body.getReader();
                const dec = new TextDecoder();
                let buf = '';
                for (;;) {
                    const chunk = await reader.read();
                    if (chunk.done)
                        break;
                    buf += dec.decode(chunk.value, { stream: true });
                    let k;
                    while ((k = buf.indexOf('\n')) >= 0) {
                        const line = buf.slice(0, k).trim();
                        buf = buf.slice(k + 1);
                        lineAt = performance.now(); /* a result's arrival: before its parse */
                        if (line !== '' && onEvent(me, JSON.parse(line)))
                            ended = true;
                    }
                    failures = 0;
                }
            } catch (e) {
                if (me.stopped)
                    return;
            }
            if (ended || me.stopped)
                break;
            /* the connection ended before the final event: resume from the last one seen */
            failures++;
            if (failures > 30) {
                setState('the connection to the server was lost');
                break;
            }
            myo.resumes++;
            setState('connection dropped: resuming after event ' + me.lastSeq);
            await new Promise((ok) => setTimeout(ok, Math.min(200 * failures, 3000)));
        }
        if (current === me) {
            $('cancel').disabled = true;
            myo.drop = null;
        }
    }

    /* One event; true when it is the final one. */
    function onEvent(me, ev) {
        if (me.stopped || typeof ev.seq !== 'number')
            return false; /* a heartbeat has no seq */
        if (ev.seq <= me.lastSeq)
            return false;
        me.lastSeq = ev.seq;
        myo.seen.push(ev.seq);
        $('p-events').textContent = String(myo.seen.length);
        if (ev.type === 'queued' || ev.type === 'started') {
            setState(ev.type === 'queued' ? 'queued' : 'solving');
            noteJob(me.id, { status: ev.type === 'queued' ? 'queued' : 'running' });
        } else if (ev.type === 'iteration') {
            setState('solving');
            $('p-iter').textContent = String(ev.iteration);
            $('p-obj').textContent = fmt(ev.objective);
            $('p-inf').textContent = fmt(ev.inf_pr);
            me.iterations.push([me.iterations.length, ev.objective, Math.max(ev.inf_pr, 1e-16)]);
            scheduleProgress(me);
        } else if (FINAL.indexOf(ev.type) >= 0) {
            myo.finalSeen = true;
            if (ev.type === 'result' && ev.result) {
                myo.timings = { resultArrived: lineAt };
                setState('done: ' + ev.result.solver.status);
                /* the plan before moves to B: solving again compares the two */
                const prev = myo.slots.a;
                if (prev !== null && prev.id !== me.id)
                    showResult('b', prev.job, prev.result);
                showResult('a', { id: me.id, status: ev.status }, ev.result);
            } else if (ev.type === 'failed') {
                setState('failed: ' + (ev.error ? ev.error.message : ''));
            } else {
                setState('cancelled');
            }
            /* after the result's plots: they are what the user waits for */
            noteJob(me.id, { status: ev.status });
            progressPlot(me.iterations);
            return true;
        }
        return false;
    }

    let progressTimer = 0;

    function scheduleProgress(me) {
        if (progressTimer !== 0)
            return;
        progressTimer = setTimeout(() => {
            progressTimer = 0;
            if (current === me)
                progressPlot(me.iterations);
        }, 250);
    }

    let progressGraph = null;

    function progressPlot(rows) {
        if (typeof Dygraph === 'undefined')
            return;
        const el = $('progress-plot');
        if (rows.length === 0) {
            if (progressGraph !== null)
                progressGraph.destroy();
            progressGraph = null;
            el.textContent = '';
            return;
        }
        if (progressGraph === null) {
            const labels = ['iteration', 'objective', 'infeasibility'];
            const colors = [COLORS[0], COLORS[1]];
            el.textContent = '';
            const area = document.createElement('div');
            area.className = 'plot-area';
            el.appendChild(area);
            const lg = legendBox(el, labels, colors);
            progressGraph = new Dygraph(area, rows, {
                labels: labels,
                series: { infeasibility: { axis: 'y2' } },
                axes: { y: AXES.y, y2: Object.assign({ logscale: true }, AXES.y2) },
                ylabel: 'objective', y2label: 'infeasibility', xlabel: 'iteration',
                colors: colors,
                highlightCallback: (e, x, points) => lg.show(x, points),
                unhighlightCallback: () => lg.clear(),
            });
        } else {
            progressGraph.updateOptions({ file: rows });
        }
    }

    async function cancel() {
        if (current === null)
            return;
        $('cancel').disabled = true;
        const r = await api('DELETE', '/v1/jobs/' + current.id);
        if (!r.ok && r.status !== 409) {
            showProblem(r, 'the job could not be cancelled');
            $('cancel').disabled = false;
            return;
        }
        setState(r.status === 409 ? 'already finished' : 'cancelling');
    }

    /* ---------------------------------------------------------------- results */

    function fmt(v, digits) {
        if (v === null || v === undefined)
            return '-';
        if (typeof v !== 'number')
            return String(v);
        const a = Math.abs(v);
        if (a !== 0 && (a < 1e-3 || a >= 1e5))
            return v.toExponential(digits || 3);
        return v.toPrecision(digits || 4);
    }

    /* dygraphs' legend plugin sets a style attribute on every draw, which the page's
     * Content-Security-Policy refuses (style-src 'self'): it is left out, and each plot gets
     * a legend of its own below it, built as DOM nodes (element.style is not inline markup),
     * showing the values under the pointer. */
    function withoutLegendPlugin() {
        if (typeof Dygraph !== 'undefined' && Dygraph.Plugins && Dygraph.Plugins.Legend)
            Dygraph.PLUGINS = Dygraph.PLUGINS.filter((p) => p !== Dygraph.Plugins.Legend);
    }

    function legendBox(container, labels, colors) {
        const box = document.createElement('div');
        box.className = 'legend';
        const x = document.createElement('span');
        x.className = 'legend-x';
        box.appendChild(x);
        const values = [];
        labels.slice(1).forEach((label, i) => {
            const item = document.createElement('span');
            item.className = 'legend-item';
            const swatch = document.createElement('span');
            swatch.className = 'legend-swatch';
            swatch.style.backgroundColor = colors[i % colors.length];
            const v = document.createElement('span');
            v.className = 'legend-value';
            item.append(swatch, document.createTextNode(label + ' '), v);
            box.appendChild(item);
            values.push(v);
        });
        container.appendChild(box);
        return {
            show: (xv, points) => {
                x.textContent = fmt(xv) + ':';
                for (const v of values)
                    v.textContent = '';
                for (const p of points) {
                    const k = labels.indexOf(p.name) - 1;
                    if (k >= 0)
                        values[k].textContent = fmt(p.yval);
                }
            },
            clear: () => {
                x.textContent = '';
                for (const v of values)
                    v.textContent = '';
            },
        };
    }

    const tick = (v) => fmt(v, 3);
    const AXES = {
        y: { axisLabelWidth: 56, axisLabelFormatter: tick },
        y2: { axisLabelWidth: 64, axisLabelFormatter: tick, independentTicks: true },
    };

    function plot(container, title, labels, rows, opts) {
        const div = document.createElement('div');
        div.className = 'plot';
        div.setAttribute('role', 'img');
        div.setAttribute('aria-label', title + ': ' + labels.slice(1).join(', ') + ' against time');
        const h = document.createElement('h4');
        h.textContent = title;
        container.append(h, div);
        if (typeof Dygraph === 'undefined') {
            div.textContent = 'the charting library is missing (see the daemon\'s --asset-dir)';
            return null;
        }
        const colors = (opts && opts.colors) || COLORS;
        const lg = legendBox(container, labels, colors);
        const g = new Dygraph(div, rows, Object.assign({
            labels: labels, xlabel: 'time [s]', colors: colors, strokeWidth: 1.5,
            axes: AXES,
            highlightCallback: (e, x, points) => lg.show(x, points),
            unhighlightCallback: () => lg.clear(),
            drawCallback: (graph, initial) => {
                if (initial && myo.timings.resultArrived !== undefined &&
                    myo.timings.firstPlot === undefined)
                    myo.timings.firstPlot = performance.now();
            },
        }, opts || {}));
        div.dataset.series = String(labels.length - 1);
        return g;
    }

    function columns(time, arrays) {
        const rows = new Array(time.length);
        for (let i = 0; i < time.length; i++) {
            const row = [time[i]];
            for (const a of arrays)
                row.push(a[i]);
            rows[i] = row;
        }
        return rows;
    }

    function summaryRow(dl, term, value) {
        const dt = document.createElement('dt');
        dt.textContent = term;
        const dd = document.createElement('dd');
        dd.textContent = value;
        dl.append(dt, dd);
    }

    function showResult(slot, job, res) {
        const old = myo.slots[slot];
        if (old !== null)
            for (const g of old.graphs)
                g.destroy();
        const box = $('slot-' + slot).querySelector('.slot-body');
        box.textContent = '';
        box.dataset.job = job.id;
        const graphs = [];
        myo.slots[slot] = { id: job.id, job: job, result: res, graphs: graphs };

        const sv = res.solver || {};
        const ix = res.indices || {};
        const dl = document.createElement('dl');
        dl.className = 'summary';
        summaryRow(dl, 'job', job.id);
        summaryRow(dl, 'solver', (sv.status || '') + ', ' + (sv.iterations || 0) + ' iterations, ' +
            fmt(sv.wall_time_s, 3) + ' s');
        if (sv.message)
            summaryRow(dl, 'in words', sv.message);
        summaryRow(dl, 'objective', fmt(sv.objective));
        summaryRow(dl, 'fatigue index Σ∫Mf^' + ix.exponent + ' dt', fmt(ix.fatigue_s) + ' s');
        summaryRow(dl, 'activation index Σ∫a^' + ix.exponent + ' dt', fmt(ix.activation_s) + ' s');
        summaryRow(dl, 'endurance', res.endurance_s === null || res.endurance_s === undefined
            ? 'held through the horizon' : fmt(res.endurance_s) + ' s');
        /* a number for the endurance objective only (null otherwise, or when it holds) */
        if (typeof res.static_endurance_s === 'number')
            summaryRow(dl, 'static strategy endurance', fmt(res.static_endurance_s) + ' s');
        const ver = res.verification || {};
        summaryRow(dl, 'verification', (ver.passed ? 'passed' : 'NOT passed') +
            ', max moment residual ' + fmt(ver.max_moment_residual_nm) + ' N m');
        box.appendChild(dl);

        const per = document.createElement('table');
        per.className = 'indices';
        const cap = document.createElement('caption');
        cap.textContent = 'per muscle';
        per.appendChild(cap);
        const head = per.insertRow();
        for (const t of ['muscle', 'fatigue index [s]', 'activation index [s]']) {
            const th = document.createElement('th');
            th.scope = 'col';
            th.textContent = t;
            head.appendChild(th);
        }
        for (const m of ix.per_muscle || []) {
            const tr = per.insertRow();
            tr.insertCell().textContent = m.name;
            tr.insertCell().textContent = fmt(m.fatigue_s);
            tr.insertCell().textContent = fmt(m.activation_s);
        }
        box.appendChild(per);

        const dl2 = document.createElement('p');
        const json = actionButton('download JSON', 'download this result as JSON', () => download(job.id, 'json'));
        const csv = actionButton('download CSV', 'download this result as CSV', () => download(job.id, 'csv'));
        dl2.append(json, csv);
        box.appendChild(dl2);

        const t = res.time_s || [];
        const ms = res.muscles || [];
        const names = ms.map((m) => m.name);
        const add = (g) => {
            if (g !== null)
                graphs.push(g);
        };
        add(plot(box, 'Excitation u', ['t'].concat(names), columns(t, ms.map((m) => m.excitation)),
            { valueRange: [0, 1.02], ylabel: 'u' }));
        add(plot(box, 'Force', ['t'].concat(names), columns(t, ms.map((m) => m.force_n)),
            { ylabel: 'F [N]' }));
        const residual = res.moment_residual_nm || [];
        const demand = Array.isArray(res.demand_nm) ? res.demand_nm
            : t.map(() => res.demand_nm);
        const moment = residual.map((r, i) => demand[i] + r);
        add(plot(box, 'Moment against demand', ['t', 'moment', 'demand', 'residual'],
            columns(t, [moment, demand, residual]), {
                ylabel: 'moment [N m]', y2label: 'residual [N m]',
                valueRange: [0, 1.25 * Math.max.apply(null, moment.concat(demand).map(Math.abs).concat([1e-9]))],
                series: { residual: { axis: 'y2' }, demand: { strokePattern: [6, 3] } },
                colors: [COLORS[0], COLORS[6], COLORS[1]],
            }));
        ms.forEach((m) => {
            add(plot(box, 'Fibres of ' + m.name, ['t', 'Ma ' + m.name, 'Mr ' + m.name, 'Mf ' + m.name],
                columns(t, [m.active, m.resting, m.fatigued]),
                { valueRange: [0, 1.02], ylabel: 'fraction', colors: [COLORS[1], COLORS[2], COLORS[0]] }));
        });
        if (slot === 'a' && myo.timings.resultArrived !== undefined && myo.timings.plotsDone === undefined)
            myo.timings.plotsDone = performance.now();
        $('slot-' + slot + '-title').textContent = 'Result ' + slot.toUpperCase() + ': ' +
            (job.status || '') + ' (' + (sv.status || '') + ')';
    }

    /* ---------------------------------------------------------------- start */

    myo.buildRequest = buildRequest;

    function start() {
        withoutLegendPlugin();
        const saved = sessionStorage.getItem(TOKEN_KEY);
        if (saved !== null)
            $('token').value = saved;
        $('token').addEventListener('change', () => {
            const t = token();
            if (t === '')
                sessionStorage.removeItem(TOKEN_KEY);
            else
                sessionStorage.setItem(TOKEN_KEY, t);
            $('token').removeAttribute('aria-invalid');
            $('token-error').textContent = '';
            serverJobs = null;
            loadPresets().then((ok) => {
                if (ok)
                    refreshJobs();
            });
        });
        $('preset').addEventListener('change', () => {
            if ($('preset').value !== '')
                applyPreset($('preset').value);
            else
                $('preset-source').textContent = '';
        });
        $('add-muscle').addEventListener('click', () => {
            const rows = readRows();
            rows.push({ name: 'M' + (rows.length + 1), order: 'normal' });
            renderMuscles(rows);
            $('preset').value = '';
            $('m-' + (rows.length - 1) + '-name').focus();
        });
        $('muscles').addEventListener('input', () => {
            $('preset').value = '';
        });
        $('show-model').addEventListener('change', () => showModel($('show-model').checked));
        $('initial_kind').addEventListener('change', updateVisibility);
        $('method').addEventListener('change', updateVisibility);
        $('plan').addEventListener('submit', submit);
        $('cancel').addEventListener('click', cancel);
        if (typeof Dygraph === 'undefined')
            notice('the charting library did not load: results are listed, not plotted (the ' +
                'daemon\'s --asset-dir must hold dygraph.min.js, Debian package libjs-dygraphs)');
        updateVisibility();
        renderJobs();
        loadPresets().then((ok) => {
            if (ok)
                refreshJobs();
        });
    }

    if (document.readyState === 'loading')
        document.addEventListener('DOMContentLoaded', start);
    else
        start();
})();
