# src/cli/meson.build — myoshare, the command-line program (solve, validate, presets, sweep):
# the same library call as the daemon's workers. The executable is declared in src/meson.build,
# so that it stays build/src/myoshare.
cli_deps = [codec_dep, optimize_dep]
cli_sources = files('myoshare.c', 'sweep_cmd.c')
