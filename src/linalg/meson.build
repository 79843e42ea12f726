# src/linalg/meson.build — myo_linalg: the frontal LDL^T factorization (frontal.c), which the
# Ipopt adapter puts in Ipopt's MA27 slot. No allocation, no I/O; libm only.
# Its dense kernels need -O3 to be vectorized by gcc 12 (at -O2 it vectorizes only loops
# without a remainder): measured in docs/performance.md
linalg_deps = [m_dep]
linalg_lib = static_library('myo_linalg', 'frontal.c', c_args : ['-O3'],
  include_directories : inc, dependencies : linalg_deps)
linalg_dep = declare_dependency(link_with : linalg_lib, include_directories : inc,
  dependencies : linalg_deps)
