# src/store/meson.build — myo_store: the job vocabulary (job.c: ids, statuses, reasons, events)
# and the durable job store behind store.h (store.c forwards to the backend chosen at open),
# one backend per file: store_sqlite.c, the only place with SQLite, and store_pg.c, the only
# place with libpq (neither passed on).
store_deps = [model_dep, sqlite_dep, pq_dep, threads_dep]
store_lib = static_library('myo_store', 'job.c', 'store.c', 'store_sqlite.c', 'store_pg.c',
  include_directories : inc, dependencies : store_deps)
store_dep = declare_dependency(link_with : store_lib, dependencies : [model_dep, threads_dep])
