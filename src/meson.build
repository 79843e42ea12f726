# The layers of src/, bottom first: one folder per static library, each given in its own
# meson.build only the dependencies it may use (STYLE.md).
#   linalg      the frontal factorization (libm)
#   model       statuses, problems, the physiological model, trajectories, results (libm)
#   transcribe  a problem as a plain NLP: collocation, Fourier, the static strategy
#   verify      the exact re-simulation of a solution
#   optimize    myo_solve() and the Ipopt adapter (the only place with Ipopt)
#   codec       JSON <-> structs (the only place with cJSON)
#   cli         myoshare
# and, with libmicrohttpd (-Dservice), the daemon's (src/service/meson.build)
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

# the daemon (src/service/meson.build): only when libmicrohttpd is there (-Dservice)
subdir('service')
