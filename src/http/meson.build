# src/http/meson.build — myo_http: the HTTP API of myoshared (http.c, the only place with
# libmicrohttpd), its access control (auth.c: bearer tokens hashed with GnuTLS, per-client
# limits), the documents it serves (render.c) and the planning page (page.c; the page's own
# files in page/ are compiled in by embed.py, the charting library is read from --asset-dir).
# Neither library is passed on.
http_deps = [jobs_dep, log_dep, codec_dep, microhttpd_dep, gnutls_dep, threads_dep, m_dep]
page_sources = files('page/index.html', 'page/app.js', 'page/app.css', 'page/favicon.svg')
page_embedded = custom_target('page_embedded', output : 'page_embedded.c',
  input : ['embed.py'] + page_sources,
  command : [find_program('python3'), '@INPUT0@', '@OUTPUT@', page_sources])
# Debian's libjs-dygraphs (deploy/install-deps.sh installs it); --asset-dir overrides
asset_dir = get_option('asset_dir')
http_lib = static_library('myo_http', 'http.c', 'auth.c', 'render.c', 'page.c', page_embedded,
  include_directories : inc, dependencies : http_deps,
  c_args : ['-DMYO_ASSET_DIR="@0@"'.format(asset_dir)])
http_dep = declare_dependency(link_with : http_lib,
  dependencies : [jobs_dep, log_dep, codec_dep, threads_dep, m_dep])
# `meson install`: the page's files beside the daemon's other data, for reference and for a
# proxy that serves them itself (deploy/nginx/); the daemon serves its compiled-in copy
install_data(page_sources, install_dir : get_option('datadir') / 'myoshare' / 'page')
# ... and the charting library next to them, as Debian links its libjs-* packages: a symlink
# to where the package installed it (the page's lib/)
install_symlink('lib', pointing_to : asset_dir,
  install_dir : get_option('datadir') / 'myoshare' / 'page')
