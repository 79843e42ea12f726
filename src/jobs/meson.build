# src/jobs/meson.build — myo_jobs: the job table (jobs.c), the sweeps' runner (sweeps.c), the
# worker pool and its supervisor (pool.c) and the worker process that solves one job at a time
# (worker.c). No HTTP, no JSON library, no numerics of its own: a worker calls myo_solve().
jobs_deps = [log_dep, store_dep, codec_dep, optimize_dep, threads_dep, m_dep]
jobs_lib = static_library('myo_jobs', 'jobs.c', 'sweeps.c', 'pool.c', 'worker.c',
  include_directories : inc, dependencies : jobs_deps)
jobs_dep = declare_dependency(link_with : jobs_lib, dependencies : jobs_deps)
