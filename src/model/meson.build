# src/model/meson.build — myo_model: statuses, problems (defaults, validation, presets), the
# physiological model, trajectories and results. libm only: no I/O, no threads.
model_deps = [m_dep]
model_lib = static_library('myo_model', 'status.c', 'result.c', 'model.c', 'problem.c',
  'trajectory.c', 'stimulation.c', include_directories : inc, dependencies : model_deps)
model_dep = declare_dependency(link_with : model_lib, include_directories : inc,
  dependencies : model_deps)
