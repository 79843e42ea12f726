# api/.redocly.lint-ignore.yaml — the operations tagged not-allowed in openapi.yaml declare a
# 405 and no success, by design (see redocly.yaml). Made by redocly lint --generate-ignore-file.
# This file instructs Redocly's linter to ignore the rules contained for specific parts of your API.
# See https://redocly.com/docs/cli/ for more information.
openapi.yaml:
  operation-2xx-response:
    - '#/paths/~1v1~1jobs/get/responses'
    - '#/paths/~1v1~1jobs~1{id}/put/responses'
    - '#/paths/~1v1~1jobs~1{id}~1events/delete/responses'
    - '#/paths/~1v1~1jobs~1{id}~1result/delete/responses'
    - '#/paths/~1v1~1solve/get/responses'
    - '#/paths/~1v1~1sweeps/get/responses'
    - '#/paths/~1v1~1presets/post/responses'
    - '#/paths/~1livez/post/responses'
    - '#/paths/~1readyz/post/responses'
    - '#/paths/~1metrics/post/responses'
