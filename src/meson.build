# Layers, each a static library given only the dependencies it may use (STYLE.md):
#   core  — the model, transcriptions, simulation: libm only, no I/O
#   nlp   — the only place with Ipopt
#   codec — the only place with cJSON
# the frontal factorization's dense kernels need -O3 to be vectorized by gcc 12 (at -O2 it
# vectorizes only loops without a remainder): measured in docs/performance.md
frontal_lib = static_library('myo_frontal', 'core/frontal.c', c_args : ['-O3'],
  include_directories : inc, dependencies : [m_dep])
core_lib = static_library('myo_core',
  'core/status.c', 'core/result.c', 'core/model.c', 'core/problem.c', 'core/simulate.c',
  'core/trajectory.c', 'core/static_opt.c', 'core/collocation.c', 'core/verify.c',
  'core/fourier.c',
  link_with : frontal_lib, include_directories : inc, dependencies : [m_dep])
core_dep = declare_dependency(link_with : core_lib, include_directories : inc,
  dependencies : [m_dep])

nlp_lib = static_library('myo_nlp', 'core/nlp.c', 'core/solve.c', 'core/fourier_run.c',
  'core/host.c',
  include_directories : inc, dependencies : [core_dep, ipopt_dep, threads_dep])
nlp_dep = declare_dependency(link_with : nlp_lib, dependencies : [core_dep, ipopt_dep, threads_dep])

codec_lib = static_library('myo_codec', 'codec/codec.c',
  include_directories : inc, dependencies : [core_dep, cjson_dep])
codec_dep = declare_dependency(link_with : codec_lib, dependencies : [core_dep])

myoshare_exe = executable('myoshare', 'cli/myoshare.c',
  c_args : ['-DMYO_VERSION="@0@"'.format(meson.project_version())],
  dependencies : [codec_dep, nlp_dep], install : true)

# the daemon (src/service/meson.build): only when libmicrohttpd is there (-Dservice)
subdir('service')
