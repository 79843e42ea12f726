# src/transcribe/meson.build — myo_transcribe: a problem as a plain NLP (nlp.h): the collocation
# and Fourier transcriptions, and the static strategy that starts them. No Ipopt, no I/O.
transcribe_deps = [model_dep, m_dep]
transcribe_lib = static_library('myo_transcribe', 'static_opt.c', 'collocation.c', 'fourier.c',
  include_directories : inc, dependencies : transcribe_deps)
transcribe_dep = declare_dependency(link_with : transcribe_lib, dependencies : transcribe_deps)
