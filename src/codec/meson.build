# src/codec/meson.build — myo_codec: JSON requests to problems, results and progress to JSON,
# sweep documents to variant requests and results to summary rows (codec.c, sweep.c: the only
# places with cJSON). Never touches a socket; cJSON is not passed on.
codec_deps = [model_dep, cjson_dep]
codec_lib = static_library('myo_codec', 'codec.c', 'export.c', 'sweep.c', 'sweep_plan.c',
  include_directories : inc,
  dependencies : codec_deps)
codec_dep = declare_dependency(link_with : codec_lib, dependencies : [model_dep])
