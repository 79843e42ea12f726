project('myoshare', 'c',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>= 1.0.0',
  default_options : ['c_std=c11', 'warning_level=2', 'werror=true', 'buildtype=debugoptimized'])

cc = meson.get_compiler('c')
add_project_arguments('-D_POSIX_C_SOURCE=200809L', '-D_DEFAULT_SOURCE', language : 'c')
add_project_arguments(cc.get_supported_arguments(['-Wshadow', '-Wstrict-prototypes',
  '-Wmissing-prototypes', '-Wno-unused-parameter']), language : 'c')

m_dep = cc.find_library('m')
ipopt_dep = dependency('ipopt')
cjson_dep = dependency('libcjson')
threads_dep = dependency('threads')

inc = include_directories('include', 'src')

subdir('src')
subdir('tests')

# one SCOTCH thread: reproducible MUMPS orderings (include/myoshare/solve.h)
test_env = ['SCOTCH_PTHREAD_NUMBER=1']
add_test_setup('plain', env : test_env, is_default : true)
valgrind = find_program('valgrind', required : false)
if valgrind.found()
  # MYO_TEST_VALGRIND: tests/unit/test_fourier_solve.c leaves out its one long solve
  add_test_setup('valgrind', env : test_env + ['MYO_TEST_VALGRIND=1'],
    exe_wrapper : [valgrind, '--error-exitcode=1', '--leak-check=full', '--errors-for-leak-kinds=definite',
      '--track-origins=yes', '--suppressions=' + meson.project_source_root() / 'tests/valgrind.supp'],
    timeout_multiplier : 40)
endif
