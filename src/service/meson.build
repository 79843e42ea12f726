# src/service/meson.build — myoshared, the HTTP daemon (main.c: flags, start-up, signals,
# drain; with --worker, a worker process). Built by src/meson.build when libmicrohttpd and
# GnuTLS are found (-Dservice=auto) or required (-Dservice=enabled).
service_deps = [http_dep, jobs_dep, store_dep, log_dep, codec_dep, threads_dep, m_dep]
myoshared_exe = executable('myoshared', 'main.c',
  c_args : ['-DMYO_VERSION="@0@"'.format(meson.project_version()),
    '-DMYO_ASSET_DIR="@0@"'.format(asset_dir)],
  include_directories : inc, dependencies : service_deps, install : true)
