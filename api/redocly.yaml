# api/redocly.yaml — lint configuration for api/openapi.yaml (tests/api/lint.sh).
extends:
  - recommended
rules:
  # the daemon has no authentication of its own: it listens on loopback behind a TLS proxy
  # (deploy/nginx/), and `security: []` says so explicitly
  security-defined: off
  # 127.0.0.1 is the real default address, not a placeholder
  no-server-example.com: off
  # request.schema.json states requirements inside if/then/else branches without repeating
  # the properties there (they are defined once, at the top of each object)
  no-required-schema-properties-undefined: off
  # presets, health and metrics have no client error: they take no input
  operation-4xx-response: off
