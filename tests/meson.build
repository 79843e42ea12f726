unit_tests = {
  'problem' : [model_dep],
  'codec' : [codec_dep, cjson_dep],
  'sweep' : [codec_dep],
  'model' : [model_dep],
  'simulate' : [verify_dep],
  'collocation' : [transcribe_dep],
  'frontal' : [linalg_dep],
  'fourier' : [transcribe_dep],
  'fourier_solve' : [optimize_dep],
  'solve' : [optimize_dep],
  'host' : [optimize_dep],
  'profile' : [optimize_dep, codec_dep, cjson_dep],
}
foreach name, deps : unit_tests
  t = executable('test_' + name, 'unit/test_' + name + '.c', dependencies : deps,
    include_directories : inc)
  # the solve tests take 35-70 s under ASan on this machine: room for a loaded one
  test(name, t, suite : 'unit', timeout : 300)
endforeach

# codec: schema, fuzz replay, CLI (tests/schema, tests/fuzz, tests/integration)
python3_sys = find_program('/usr/bin/python3', required : false)
if python3_sys.found()
  test('schema', python3_sys, args : [files('schema/validate.py'), meson.project_source_root()],
    suite : 'schema')
  # the layers of src/ (tests/layers/layers.txt): every #include points down an edge listed
  # there, no include circle, and every folder's meson.build gives its library those
  # dependencies and no others
  test('layers', python3_sys, args : [files('layers/check_layers.py'),
    meson.project_source_root()], suite : 'schema')
endif

fuzz_request_replay = executable('fuzz_request_replay', 'fuzz/fuzz_request.c', 'fuzz/replay.c',
  dependencies : [codec_dep], include_directories : inc)
test('fuzz_request', fuzz_request_replay,
  args : [meson.current_source_dir() / 'fuzz' / 'corpus' / 'request'], suite : 'fuzz',
  timeout : 120)
# the sweep expansion (src/codec/sweep.c) under the same kind of replay
fuzz_sweep_replay = executable('fuzz_sweep_replay', 'fuzz/fuzz_sweep.c', 'fuzz/replay.c',
  dependencies : [codec_dep], include_directories : inc)
test('fuzz_sweep', fuzz_sweep_replay,
  args : [meson.current_source_dir() / 'fuzz' / 'corpus' / 'sweep'], suite : 'fuzz',
  timeout : 120)
if get_option('fuzz').enabled()
  if not cc.has_argument('-fsanitize=fuzzer-no-link')
    error('-Dfuzz=enabled needs a compiler with libFuzzer: CC=clang meson setup ...')
  endif
  # the library sources compiled again, instrumented for coverage
  executable('fuzz_request', 'fuzz/fuzz_request.c', '../src/codec/codec.c',
    '../src/codec/export.c', '../src/model/problem.c', '../src/model/model.c',
    '../src/model/status.c', '../src/model/result.c', '../src/model/stimulation.c',
    '../src/model/trajectory.c',
    dependencies : [cjson_dep, m_dep], include_directories : inc,
    c_args : ['-fsanitize=fuzzer,address,undefined'],
    link_args : ['-fsanitize=fuzzer,address,undefined'])
  executable('fuzz_sweep', 'fuzz/fuzz_sweep.c', '../src/codec/sweep.c',
    '../src/codec/sweep_plan.c', '../src/codec/codec.c',
    '../src/codec/export.c', '../src/model/problem.c', '../src/model/model.c',
    '../src/model/status.c', '../src/model/result.c', '../src/model/stimulation.c',
    '../src/model/trajectory.c', dependencies : [cjson_dep, m_dep], include_directories : inc,
    c_args : ['-fsanitize=fuzzer,address,undefined'],
    link_args : ['-fsanitize=fuzzer,address,undefined'])
endif

bash_prog = find_program('bash')
# cli solves a small sweep and its variants alone (issue #19): 118 s under ASan on the loaded
# 2-core machine, so room for a slower one
test('cli', bash_prog, args : [files('integration/test_cli.sh'), myoshare_exe,
  meson.project_source_root()], suite : 'integration', timeout : 400)
test('examples', bash_prog, args : [files('integration/test_examples.sh'), myoshare_exe,
  meson.project_source_root()], suite : 'integration', timeout : 1800, is_parallel : false)

# benchmarks: `meson test -C build --benchmark` (never part of the normal suites).
# 'suite' is tests/bench/run --quick (about 2 minutes; the full run is `tests/bench/run`, see
# docs/performance.md); bench_solve stays for `bench_solve --table2` (docs/reproduction.md).
bench_solve = executable('bench_solve', 'bench/bench_solve.c',
  dependencies : [codec_dep, optimize_dep],
  include_directories : inc)
# warm starts between a sweep's neighbours, cold and warm in one process (docs/performance.md,
# "Sweeps"): a tool to run by hand, `build/tests/bench_warm SWEEP.json`
bench_warm = executable('bench_warm', 'bench/bench_warm.c',
  dependencies : [codec_dep, optimize_dep],
  include_directories : inc)
# the frontal factorization on the collocation's KKT matrices (docs/performance.md)
bench_frontal = executable('bench_frontal', 'bench/bench_frontal.c',
  dependencies : [linalg_dep, transcribe_dep],
  include_directories : inc)
benchmark('frontal', bench_frontal, timeout : 300)
if python3_sys.found()
  benchmark('suite', python3_sys, args : [files('bench/run'), '--quick', '--build',
    meson.project_build_root(), '--out', meson.current_build_dir() / 'bench-quick'],
    timeout : 900)
  # the scipy baseline is a fair competitor: same model, same objective definitions (77 without
  # python3-scipy)
  test('scipy_baseline', python3_sys, args : [files('bench/test_baseline.py'), myoshare_exe,
    meson.project_source_root()], suite : 'integration', timeout : 600)
endif
if python3_sys.found()
  test('api_doc', python3_sys, args : [files('schema/api_doc.py'), meson.project_source_root(),
    '--check'], suite : 'schema')
endif

# issue #2 robustness: generated muscle sets, horizons up to and past the endurance limit
# (plain build only: ~30 s)
test_robust = executable('test_robust', 'unit/test_robust.c', dependencies : [optimize_dep],
  include_directories : inc)
test('robust', test_robust, suite : 'robustness', timeout : 600, is_parallel : false)

# the daemon (src/log, store, jobs, http, service): its modules without processes or HTTP
# (unit), then the HTTP suite: each group starts its own daemons on 127.0.0.1 port 0; not in
# parallel (they time solves)
if microhttpd_dep.found() and gnutls_dep.found()
  test_service = executable('test_service', 'unit/test_service.c', dependencies : [http_dep],
    include_directories : inc)
  test('service', test_service, suite : 'unit', timeout : 120)
  test_store = executable('test_store', 'unit/test_store.c', dependencies : [jobs_dep],
    include_directories : inc)
  test('store', test_store, suite : 'unit', timeout : 120)
  # issue #19: the sweeps' runner woken by its children's starts and ends, not by polling
  test_sweeps_runner = executable('test_sweeps_runner', 'unit/test_sweeps_runner.c',
    dependencies : [jobs_dep], include_directories : inc)
  test('sweeps_runner', test_sweeps_runner, suite : 'unit', timeout : 300)
  # the same suite on PostgreSQL, on a throwaway server of its own (tests/pg/pg_cluster.sh;
  # 77 without postgresql-15); `postgresql://` names the database by the PG* variables.
  # Suite integration: it needs a server, and the valgrind setup (unit suite) would wrap
  # bash, not test_store.
  test('store_pg', bash_prog, args : [files('pg/pg_cluster.sh'), 'run', test_store,
    'postgresql://'], suite : 'integration', timeout : 300)
  if python3_sys.found()
    service_env = ['LSAN_OPTIONS=suppressions=' + meson.current_source_dir() / 'lsan.supp'
      + ':print_suppressions=0',
      'MYO_TEST_SLOW=' + (get_option('b_sanitize') == 'none' ? '1' : '4')]
    foreach group : ['api', 'stream', 'errors', 'equivalence', 'concurrency', 'faults', 'drain',
        'retry', 'refuse', 'exports']
      test('service_' + group, python3_sys, args : [files('integration/test_service.py'), group,
        myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
        suite : 'integration', is_parallel : false, timeout : 900)
    endforeach
    # the README's commands, run against a real daemon as a newcomer runs them
    test('readme', python3_sys, args : [files('integration/test_readme.py'), 'readme',
      myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
      suite : 'integration',
      is_parallel : false, timeout : 600)
    # issue #4: access control and limits against abuse (tests/integration/test_access.py)
    foreach group : ['auth', 'tls', 'limits', 'slow', 'head', 'smuggle', 'edges', 'decode']
      test('access_' + group, python3_sys, args : [files('integration/test_access.py'), group,
        myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
        suite : 'integration', is_parallel : false, timeout : 600)
    endforeach
    # issue #20: CORS (--cors-origin), the planning page's files and GET /v1/jobs
    # (tests/integration/test_page.py)
    foreach group : ['cors', 'page', 'list']
      test('page_' + group, python3_sys, args : [files('integration/test_page.py'), group,
        myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
        suite : 'integration', is_parallel : false, timeout : 300)
    endforeach
    # issue #4: the job store (crashes, faults, idempotency, retention); store_faults mounts
    # tmpfs file systems when run as root
    foreach group : ['daemon_kill', 'worker_kill', 'store_faults', 'idempotency', 'retention']
      test('durability_' + group, python3_sys, args : [files('integration/test_durability.py'),
        group, myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
        suite : 'integration', is_parallel : false, timeout : 1200)
    endforeach
    # issue #19: POST /v1/sweeps (tests/integration/test_sweeps.py): the API, and the daemon
    # SIGKILLed in the middle of a sweep
    foreach group : ['api', 'kill']
      test('sweeps_' + group, python3_sys, args : [files('integration/test_sweeps.py'), group,
        myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
        suite : 'integration', is_parallel : false, timeout : 1200)
    endforeach
    # ... and a sweep taken over by another daemon on one PostgreSQL queue (77 without it)
    test('pg_sweeps', bash_prog, args : [files('pg/pg_cluster.sh'), 'run',
      python3_sys.full_path(), files('integration/test_sweeps.py'), 'pg', myoshared_exe,
      myoshare_exe, meson.project_source_root()], env : service_env, suite : 'integration',
      is_parallel : false, timeout : 900)
    # issue 21: the daemon on the PostgreSQL store, each group on a throwaway server of its
    # own (tests/pg/pg_cluster.sh; 77 without postgresql-15)
    foreach group : ['daemon_kill', 'outage', 'shared', 'shared_outage']
      test('pg_' + group, bash_prog, args : [files('pg/pg_cluster.sh'), 'run',
        python3_sys.full_path(), files('integration/test_pg.py'), group, myoshared_exe, myoshare_exe,
        meson.project_source_root()], env : service_env, suite : 'integration',
        is_parallel : false, timeout : 900)
    endforeach
    # issue #15: api/openapi.yaml against the real daemon, through Stoplight Prism as a
    # validating proxy (tests/api/test_prism.py; deploy/install-deps.sh puts Prism in tools/;
    # 77 without it). 25 s on a quiet machine, 40 s on a busy one.
    test('openapi_prism', python3_sys, args : [files('api/test_prism.py'), 'prism',
      myoshared_exe, myoshare_exe, meson.project_source_root()], env : service_env,
      suite : 'schema', is_parallel : false, timeout : 600)
  endif
  # issue #20: the planning page in Debian's chromium, headless, through playwright-core
  # (tests/browser/page.test.js; deploy/install-deps.sh installs both; skipped without them,
  # failed without them when CI=true). Screenshots and the page's timings: build/tests/browser.
  foreach group : ['page', 'token', 'cors']
    test('browser_' + group, find_program('sh'), args : [files('browser/run.sh'), group,
      myoshared_exe, meson.project_source_root(), meson.current_build_dir() / 'browser'],
      env : ['MYO_TEST_SLOW=' + (get_option('b_sanitize') == 'none' ? '1' : '4')],
      suite : 'browser', is_parallel : false, timeout : 600)
  endforeach
  test('systemd_unit', bash_prog, args : [files('deploy/test_systemd.sh'), myoshared_exe,
    meson.project_source_root()], suite : 'integration')
  # `meson test -C build --benchmark service`: wrk load on 127.0.0.1, ~1 minute
  benchmark('service', bash_prog, args : [files('bench/service.sh'), myoshared_exe,
    myoshare_exe, meson.project_source_root()], timeout : 900)
endif
# api/openapi.yaml linted by @redocly/cli (deploy/install-deps.sh puts it in tools/; 77 without)
test('openapi', bash_prog, args : [files('api/lint.sh'), meson.project_source_root()],
  suite : 'schema', timeout : 300)

# issue #4: HTTP request handling under hostile input (tests/fuzz/fuzz_http.c): the real
# http.c, job table, logs, documents and tokens, with a stub in place of the worker pool. The
# replay runs the committed corpus through the same checks in every build (suite 'fuzz'). The
# job table runs without a store (memory only), but links the store's code.
if microhttpd_dep.found() and gnutls_dep.found()
  fuzz_http_srcs = ['fuzz/fuzz_http.c', '../src/http/http.c', '../src/jobs/jobs.c',
    '../src/log/log.c', '../src/http/render.c', '../src/http/auth.c', '../src/http/page.c',
    page_embedded,
    '../src/store/job.c', '../src/store/store.c', '../src/store/store_sqlite.c',
    '../src/store/store_pg.c']
  fuzz_http_deps = [microhttpd_dep, gnutls_dep, threads_dep, cjson_dep, m_dep, sqlite_dep, pq_dep]
  fuzz_http_replay = executable('fuzz_http_replay', fuzz_http_srcs, 'fuzz/replay.c',
    dependencies : fuzz_http_deps + [codec_dep], include_directories : inc)
  test('fuzz_http', fuzz_http_replay,
    args : [meson.current_source_dir() / 'fuzz' / 'corpus-http'], suite : 'fuzz',
    env : ['LSAN_OPTIONS=suppressions=' + meson.current_source_dir() / 'lsan.supp'],
    timeout : 300)
  if get_option('fuzz').enabled()
    executable('fuzz_http', fuzz_http_srcs, '../src/codec/codec.c', '../src/codec/export.c',
      '../src/codec/sweep.c', '../src/codec/sweep_plan.c',
      '../src/model/problem.c', '../src/model/model.c', '../src/model/status.c',
      '../src/model/result.c', '../src/model/stimulation.c', '../src/model/trajectory.c',
      dependencies : fuzz_http_deps, include_directories : inc,
      c_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'])
  endif
endif
