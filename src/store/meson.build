# src/store/meson.build — myo_store: the job vocabulary (job.c: ids, statuses, reasons, events)
# and the durable job store behind store.h, one backend per file: store_sqlite.c, the only
# place with SQLite (not passed on).
store_deps = [model_dep, sqlite_dep, threads_dep]
store_lib = static_library('myo_store', 'job.c', 'store_sqlite.c', include_directories : inc,
  dependencies : store_deps)
store_dep = declare_dependency(link_with : store_lib, dependencies : [model_dep, threads_dep])
