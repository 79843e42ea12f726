# src/log/meson.build — myo_log: JSON-lines logs on stderr, one write(2) per line. Below the
# job table, the HTTP layer and the daemon, which all log; strings are quoted by the codec.
log_deps = [codec_dep, m_dep]
log_lib = static_library('myo_log', 'log.c', include_directories : inc,
  dependencies : log_deps)
log_dep = declare_dependency(link_with : log_lib, dependencies : log_deps)
