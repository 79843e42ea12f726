# src/optimize/meson.build — myo_optimize: myo_solve() (solve.c, fourier_run.c), the Ipopt
# adapter (nlp.c, the only place with Ipopt) and the process settings of programs that solve
# (host.c). Ipopt is not passed on to what links it: nothing above includes Ipopt's headers.
optimize_deps = [linalg_dep, model_dep, transcribe_dep, verify_dep, ipopt_dep, threads_dep, m_dep]
optimize_lib = static_library('myo_optimize', 'nlp.c', 'solve.c', 'fourier_run.c', 'host.c',
  include_directories : inc, dependencies : optimize_deps)
optimize_dep = declare_dependency(link_with : optimize_lib,
  dependencies : [linalg_dep, model_dep, transcribe_dep, verify_dep, threads_dep, m_dep])
