# The layers of src/, bottom first: one folder per static library, each given in its own
# meson.build only the dependencies it may use (STYLE.md). Which folder may include which is
# written in tests/layers/layers.txt, and the test `layers` holds the tree to it.
#   linalg      the frontal factorization (libm)
#   model       statuses, problems, the physiological model, trajectories, results (libm)
#   transcribe  a problem as a plain NLP: collocation, Fourier, the static strategy
#   verify      the exact re-simulation of a solution
#   optimize    myo_solve() and the Ipopt adapter (the only place with Ipopt)
#   codec       JSON <-> structs (the only place with cJSON)
#   log         JSON-lines logs                                          \
#   store       the job vocabulary and the job store (SQLite, PostgreSQL)| the daemon's,
#   jobs        the job table, the worker pool and the worker process     | with libmicrohttpd
#   http        the HTTP API, access control, documents (libmicrohttpd)   | (-Dservice)
#   service     myoshared, the daemon                                    /
#   cli         myoshare, the command line
subdir('linalg')
subdir('model')
subdir('transcribe')
subdir('verify')
subdir('optimize')
subdir('codec')
subdir('cli')

# here, not in src/cli/, so that the program stays build/src/myoshare
myoshare_exe = executable('myoshare', cli_sources,
  c_args : ['-DMYO_VERSION="@0@"'.format(meson.project_version())],
  include_directories : inc, dependencies : cli_deps, install : true)

# the daemon: only when libmicrohttpd is there (-Dservice=auto) or required (-Dservice=enabled)
microhttpd_dep = dependency('libmicrohttpd', version : '>= 0.9.71',
  required : get_option('service'))
# SHA-256 of bearer tokens (src/http/auth.c): GnuTLS, which libmicrohttpd links already
gnutls_dep = dependency('gnutls', required : get_option('service'))
sqlite_dep = dependency('sqlite3', required : microhttpd_dep.found())
# the job store's PostgreSQL backend (src/store/store_pg.c; `--store postgresql://...`):
# Debian's libpq-dev, which deploy/install-deps.sh installs. Required with the daemon, so that
# a build never lacks a backend that docs/operations.md and the store_pg test expect.
pq_dep = dependency('libpq', required : microhttpd_dep.found())
if microhttpd_dep.found() and gnutls_dep.found()
  subdir('log')
  subdir('store')
  subdir('jobs')
  subdir('http')
  subdir('service')
else
  myoshared_exe = disabler()
endif
