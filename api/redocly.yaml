# api/redocly.yaml — lint configuration for api/openapi.yaml (tests/api/lint.sh).
extends:
  - recommended
rules:
  # 127.0.0.1 is the real default address, not a placeholder
  no-server-example.com: off
  # request.schema.json states requirements inside if/then/else branches without repeating
  # the properties there (they are defined once, at the top of each object)
  no-required-schema-properties-undefined: off
  # presets, health and metrics have no client error: they take no input
  operation-4xx-response: off
  # operation-2xx-response stays on: the operations tagged not-allowed, which declare a 405 and
  # nothing else by design, are listed in .redocly.lint-ignore.yaml
  #
  # the request examples are part of the contract (example-driven clients send them): one the
  # schema refuses is an error. allowAdditionalProperties: the rule's default forbids in every
  # subschema the properties it does not list, which refuses valid requests in
  # request.schema.json's if/then/else (its top level forbids unknown keys by itself)
  no-invalid-media-type-examples:
    severity: error
    allowAdditionalProperties: true
