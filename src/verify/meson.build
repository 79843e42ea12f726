# src/verify/meson.build — myo_verify: the exact re-simulation (simulate.c) and the check of a
# solution against it (verify.c), independent of every transcription. No I/O.
verify_deps = [model_dep, m_dep]
verify_lib = static_library('myo_verify', 'simulate.c', 'verify.c', 'schedule.c',
  include_directories : inc, dependencies : verify_deps)
verify_dep = declare_dependency(link_with : verify_lib, dependencies : verify_deps)
