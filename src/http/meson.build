# src/http/meson.build — myo_http: the HTTP API of myoshared (http.c, the only place with
# libmicrohttpd), its access control (auth.c: bearer tokens hashed with GnuTLS, per-client
# limits) and the documents it serves (render.c). Neither library is passed on.
http_deps = [jobs_dep, log_dep, codec_dep, microhttpd_dep, gnutls_dep, threads_dep, m_dep]
http_lib = static_library('myo_http', 'http.c', 'auth.c', 'render.c', include_directories : inc,
  dependencies : http_deps)
http_dep = declare_dependency(link_with : http_lib,
  dependencies : [jobs_dep, log_dep, codec_dep, threads_dep, m_dep])
