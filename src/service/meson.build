# myoshared, the HTTP daemon (src/service): built when libmicrohttpd is found (-Dservice=auto)
# or required (-Dservice=enabled). Three static libraries, so that libmicrohttpd is given to
# http.c alone (STYLE.md): myo_service (job table, worker pool, worker process, logs,
# documents; codec + solver, no JSON library), myo_store (the job vocabulary, job.c, and
# SQLite, store_sqlite.c) and myo_http (libmicrohttpd).
microhttpd_dep = dependency('libmicrohttpd', version : '>= 0.9.71',
  required : get_option('service'))
threads_dep = dependency('threads')
# SHA-256 of bearer tokens (auth.c): GnuTLS, which libmicrohttpd links already
gnutls_dep = dependency('gnutls', required : get_option('service'))
sqlite_dep = dependency('sqlite3', required : microhttpd_dep.found())

if microhttpd_dep.found() and gnutls_dep.found()
  service_lib = static_library('myo_service', 'jobs.c', 'pool.c', 'worker.c', 'log.c',
    'render.c', 'auth.c', include_directories : inc,
    dependencies : [codec_dep, optimize_dep, threads_dep, gnutls_dep])
  # the job store and the job vocabulary (job.c) it shares with the job table: SQLite is given
  # to store_sqlite.c alone
  store_lib = static_library('myo_store', 'job.c', 'store_sqlite.c', include_directories : inc,
    dependencies : [codec_dep, threads_dep, sqlite_dep])
  service_dep = declare_dependency(link_with : [service_lib, store_lib],
    dependencies : [codec_dep, optimize_dep, threads_dep, m_dep, gnutls_dep, sqlite_dep])

  http_lib = static_library('myo_http', 'http.c', include_directories : inc,
    dependencies : [service_dep, microhttpd_dep])
  http_dep = declare_dependency(link_with : http_lib,
    dependencies : [service_dep, microhttpd_dep])

  myoshared_exe = executable('myoshared', 'main.c',
    c_args : ['-DMYO_VERSION="@0@"'.format(meson.project_version())],
    include_directories : inc, dependencies : [http_dep], install : true)
else
  myoshared_exe = disabler()
endif
