openapi: 3.1.0
info:
  title: myoshare
  version: 0.1.0
  summary: Muscle force-sharing with a fatigue model, solved as a service.
  description: |
    `myoshared` takes JSON jobs — a muscle set (or a preset), a load, an objective and a
    horizon — stores and queues them, solves them with Ipopt in a pool of worker processes
    and streams the progress and the result back.

    * Every request and response body is JSON, except `/metrics` (Prometheus text), the
      event streams (NDJSON or Server-Sent Events) and a result asked for as CSV or OpenSim
      `.sto` (`GET /v1/jobs/{id}/result`).
    * Every 4xx and 5xx answer of the daemon is an RFC 9457 problem document
      (`application/problem+json`, `problem.schema.json`); validation failures list one
      `{pointer, message}` per bad field, the pointer being the RFC 6901 path in the request
      (`/headers/NAME` for a header). The exceptions are the refusals of the HTTP library
      itself, with its own small HTML body: `400` for a malformed request line or header
      line (and a malformed `Content-Length`, whose head it sends twice), `413` and `414` for
      a head beyond the memory of a connection, and `505` for an HTTP version other than 1.0
      and 1.1 (docs/security.md, What libmicrohttpd answers itself).
    * Request smuggling shapes (RFC 9112 §6.3, §5.1) are `400` and the connection is
      closed: `Content-Length` fields with different values, `Transfer-Encoding` beside
      `Content-Length`, a header field name that is empty or holds whitespace
      (`Transfer-Encoding : chunked`). Optional whitespace around a header value is not part
      of it (`Bearer TOKEN<TAB>` is `TOKEN`).
    * Every `GET` is answered to `HEAD` as well: the same status and headers, no body (but
      for the event stream, whose `HEAD` takes no stream slot and is never `204`).
    * A method a path does not support is answered `405` with an `Allow` header listing
      those it does. It is declared below (tag `not-allowed`) for the method each path is
      most likely to be sent by mistake; every other method is answered the same way. An
      unknown path is `404`.
    * `POST` bodies must be `application/json` (in any case, with any parameters such as
      `; charset=utf-8`; a body without `Content-Type` is read as JSON). Any other media
      type — `curl -d`'s `application/x-www-form-urlencoded`, and the `+json` types, which
      name other formats — is `415` with `Accept-Post: application/json`. They need a
      `Content-Length` of at most `--max-body-bytes` (`413` beyond); chunked uploads are
      `411`. All three are checked before the body is read.
    * Jobs are stored durably: the `202` is sent once the job is committed to the daemon's
      SQLite job store (`--data-dir`), and an accepted job survives a crash or restart of the
      daemon with its id, document and event log. `Idempotency-Key` makes a retried submission
      safe. A finished job can be read until retention deletes it (`--retain-days`, default
      7; `--retain-jobs`, default 10000 finished jobs); then it is `404`.
    * Access control (docs/security.md): a daemon started with `--auth-tokens` needs
      `Authorization: Bearer TOKEN` on every endpoint but `/livez` (`401` with
      `WWW-Authenticate: Bearer realm="myoshare"` otherwise, plus `error="invalid_token"`
      when the token is not known). A job belongs to the token that created it: any other
      token gets `404` for it, exactly as for a job that does not exist (not `403`: job ids
      cannot be probed). Without `--auth-tokens` the daemon listens on loopback only (unless
      given `--insecure-no-auth`) and asks for nothing. TLS: `--tls-cert`/`--tls-key`, or a
      proxy in front.
    * Limits against abuse: per client (token, or address without tokens) at most
      `--rate-limit` requests a second with bursts of `--rate-burst`, and
      `--max-streams-per-client` open event streams, beyond which the answer is `429` with
      `Retry-After` (`/livez` and `401` answers count against nothing); per job
      `--max-muscles`, `--max-intervals`, `--max-horizon-s`, `--max-time-limit-s`,
      `--max-output-values` (samples x muscles of the result, plus stimulation updates x
      channels) (`422` with the pointer of
      the field); a request head larger than `--max-header-bytes` is `431`; a request must
      arrive whole within `--connection-timeout-s`; request bodies being received at once
      are bounded in bytes (beyond, `503` with `Retry-After: 1`).
    * A submission the daemon cannot take is `503`, and nothing was accepted: the queue is
      full (`--queue-size`; `Retry-After` estimated from recent solve times), the daemon is
      draining after SIGTERM, the job store cannot commit (`Retry-After: 5`), or too many
      bodies are being received at once (`Retry-After: 1`). A retry with the
      `Idempotency-Key` of a job accepted before is `200` with that job even then.
    * CORS (docs/operations.md, Other front-ends: CORS): a daemon started with
      `--cors-origin ORIGIN` (repeatable; none by default) lets the pages of those origins call
      this API from a browser. A preflight (`OPTIONS` with `Access-Control-Request-Method`)
      from an allowed origin is `204`, before authentication, with
      `Access-Control-Allow-Methods` (the path's methods), `Access-Control-Allow-Headers:
      Authorization, Content-Type, Idempotency-Key, Last-Event-ID` and
      `Access-Control-Max-Age: 600`; every answer to it carries `Access-Control-Allow-Origin`
      (the origin) and `Access-Control-Expose-Headers: Location, Retry-After`, and every
      answer `Vary: Origin`. An origin not listed gets no CORS header (its `OPTIONS` is
      answered like any other: `405`, or `401` with tokens). Every answer carries
      `X-Content-Type-Options: nosniff`.
    * `GET /` (and `/app.js`, `/app.css`, `/favicon.svg`, `/lib/dygraph.min.js`,
      `/lib/dygraph.min.css`) is the planning page, a browser front-end of this API served
      to anyone (it holds no data), under a strict Content-Security-Policy; it is not part of
      the API and not described here (docs/operations.md, The planning page).

    Operations (flags, limits, signals, logs, metrics): docs/operations.md.
  license:
    name: MIT
    identifier: MIT
servers:
  - url: http://127.0.0.1:8080
    description: the daemon's default address (put TLS in front of it, deploy/nginx/, or give it --tls-cert)
# bearer when the daemon runs with --auth-tokens; nothing without (loopback only)
security:
  - bearer: []
  - {}
tags:
  - name: jobs
    description: Submit, follow, read and cancel solves.
  - name: reference
    description: What the service knows without a job.
  - name: operations
    description: Health and metrics, for load balancers and monitoring.
  - name: not-allowed
    description: |
      Methods a path does not support, answered `405` with `Allow`. Declared so that tools
      know the answer: one method per path, the one most likely sent by mistake; any other
      method the path does not list in `Allow` is answered the same way.

paths:
  /v1/jobs:
    post:
      tags: [jobs]
      operationId: submitJob
      summary: Submit a job
      description: |
        Validates the request and queues it. The job runs under the request's
        `solver.time_limit_s` capped by the daemon's `--job-time-limit-s` (the job document
        shows the limit in force). Follow it with `GET /v1/jobs/{id}/events` or poll
        `GET /v1/jobs/{id}`. The `202` is sent only once the job is committed to the daemon's
        job store: an accepted job survives a crash or restart of the daemon (a job that was
        running is run again, up to `--max-attempts` starts).

        With an `Idempotency-Key`, a retry of the same submission (the same key and the same
        canonical request) creates nothing and answers `200` with the same `Location` and the
        job's current document; the same key with another request is `422`. Keys are
        remembered as long as their job is retained (`--retain-days`, `--retain-jobs`).
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: |
            A client-chosen key for this submission, 1 to 255 printable ASCII characters
            (space to `~`); anything else is `400` with the pointer `/headers/Idempotency-Key`.
            Unique per client (owner); enforced by the job store, across restarts.
          schema:
            type: string
            minLength: 1
            maxLength: 255
            pattern: '^[ -~]+$'
          example: order-2026-12-14-0042
      requestBody:
        $ref: '#/components/requestBodies/Job'
      responses:
        '200':
          description: |
            An idempotent replay: the `Idempotency-Key` and the request match an earlier
            submission; nothing was created. The body is that job's current document.
          headers:
            Location:
              $ref: '#/components/headers/Location'
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '202':
          description: Queued (committed to the job store).
          headers:
            Location:
              $ref: '#/components/headers/Location'
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/submitted'
        '400':
          description: |
            The body is not well-formed JSON (`type` urn:myoshare:problem:parse, the message
            gives the byte offset), the Content-Length is invalid, the transfer encoding is
            not supported, or the `Idempotency-Key` is not 1 to 255 printable ASCII
            characters (pointer `/headers/Idempotency-Key`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/ContentTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '404': {$ref: '#/components/responses/AfterJobNotFound'}
        '409': {$ref: '#/components/responses/AfterJobUnfinished'}
        '422':
          description: |
            The request failed validation (one `errors` entry per bad field with its JSON
            pointer), or the `Idempotency-Key` was used before with another request (pointer
            `/headers/Idempotency-Key`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '431': {$ref: '#/components/responses/HeaderFieldsTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      tags: [jobs]
      operationId: listJobs
      summary: List my jobs
      description: |
        The caller's own jobs (those its token created; without `--auth-tokens`, every job),
        newest first: id, status and timestamps, as long as retention keeps them. Read a job
        with `GET /v1/jobs/{id}`. The planning page's "My jobs".
      parameters:
        - name: limit
          in: query
          required: false
          description: At most this many jobs, 1 to 200 (default 50); anything else is `400`.
          schema: {type: integer, minimum: 1, maximum: 200, default: 50}
      responses:
        '200':
          description: The jobs, newest first.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job_list'
        '400':
          description: '`limit` is not an integer from 1 to 200.'
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    head:
      tags: [jobs]
      operationId: headJobs
      summary: The job list's headers
      description: '`GET /v1/jobs` without the body.'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
    delete:
      tags: [not-allowed]
      operationId: deleteJobsNotAllowed
      summary: Jobs are cancelled one at a time
      description: |
        `DELETE /v1/jobs/{id}` cancels one job. `405`, `Allow: GET, HEAD, POST`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/jobs/{id}:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: getJob
      summary: Read a job
      description: |
        Status, timestamps, the latest progress record and, once the solve produced one, the
        result (`result.schema.json`); `error` says why a failed job failed.
      responses:
        '200':
          description: The job.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    head:
      tags: [jobs]
      operationId: headJob
      summary: Whether a job exists
      description: '`GET /v1/jobs/{id}` without the body: the status and headers only.'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '404': {$ref: '#/components/responses/HeadProblem'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
    delete:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a job
      description: |
        A queued job is cancelled at once (`200`). A running job is asked to stop (`202`):
        its worker stops at the next solver iteration and the job ends `cancelled` (a worker
        that does not stop within `--kill-grace-s` is killed). Cancelling a cancelled job is
        `200` again; a job that already succeeded or failed is `409`. A solve that finishes
        before it notices the cancel keeps its result.
      responses:
        '200':
          description: Cancelled (it was queued, or was cancelled already).
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '202':
          description: Cancel requested; the job is still running (`cancel_requested` is true).
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The job has already succeeded or failed.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    put:
      tags: [not-allowed]
      operationId: replaceJobNotAllowed
      summary: A job cannot be changed
      description: |
        A job is immutable once submitted: submit another one (and cancel this one with
        `DELETE`). `405`, `Allow: GET, HEAD, DELETE`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/jobs/{id}/events:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: streamJobEvents
      summary: Stream a job's events
      description: |
        The job's event log, from the beginning (a late subscriber gets the whole log) or
        after a sequence number, then live until the final event, then the end of the
        response. Events: `queued`, `started`, one `iteration` per solver iteration, then one
        of `result`, `failed`, `cancelled`. Every event carries its sequence number `seq`.

        * NDJSON (the default): one event object per line
          (`service.schema.json#/$defs/event`); while nothing happens for `--heartbeat-s`, a
          `{"type":"heartbeat"}` line (`#/$defs/heartbeat`; not an event: no `seq`).
        * Server-Sent Events (`Accept: text/event-stream`): `id:` is `seq`, `event:` is the
          type, `data:` the event object on one line; heartbeats are comment lines. A
          reconnecting EventSource sends `Last-Event-ID` and resumes; once the job is
          finished and nothing follows, the answer is `204`, which stops it.

        Beyond `--max-events` iteration events per job, the log keeps every 2nd, then 4th,
        ... iteration (so it still spans the whole solve); a client following live sees them
        all. The queued, started and final events are never dropped. Leaving the stream does
        not affect the job. A stream takes one of the client's `--max-streams-per-client`
        slots while it is open.
      parameters:
        - $ref: '#/components/parameters/After'
        - $ref: '#/components/parameters/LastEventId'
        - $ref: '#/components/parameters/StreamAccept'
      responses:
        '200':
          $ref: '#/components/responses/Events'
        '204':
          description: SSE only, the job is finished and no event follows `Last-Event-ID`/`after`.
        '400':
          $ref: '#/components/responses/BadResume'
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    head:
      tags: [jobs]
      operationId: headJobEvents
      summary: Whether a job's events can be streamed
      description: |
        The headers `GET` would send (`Content-Type` by `Accept`), with no body and without
        taking a stream slot; `200` even where an SSE `GET` would be `204`.
      parameters:
        - $ref: '#/components/parameters/After'
        - $ref: '#/components/parameters/LastEventId'
        - $ref: '#/components/parameters/StreamAccept'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '400': {$ref: '#/components/responses/HeadProblem'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '404': {$ref: '#/components/responses/HeadProblem'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
    delete:
      tags: [not-allowed]
      operationId: deleteJobEventsNotAllowed
      summary: The event log cannot be deleted
      description: |
        Leaving a stream does not need a request, and cancelling the job is
        `DELETE /v1/jobs/{id}`. `405`, `Allow: GET, HEAD`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/jobs/{id}/result:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: getJobResult
      summary: Read a job's result (JSON, CSV or OpenSim .sto)
      description: |
        The result of a job alone, in the representation asked for (docs/api.md, Result
        exports): `Accept: application/json` (the default, also for no `Accept`, `*/*` and
        `application/*`) the result document (`result.schema.json`), `text/csv` (also
        `text/*`) a table of one row per sample (`time_s`, then `M.excitation`, `M.active`,
        `M.resting`, `M.fatigued`, `M.activation`, `M.force_n` per muscle `M`, then
        `moment_residual_nm`; RFC 4180, CRLF), `application/vnd.opensim.sto` OpenSim's
        storage format, version 1 (the excitations and states; tab-separated). The highest
        `q` wins, ties in that order; `?format=` overrides `Accept`, for download links.
        `?format=schedule` (by the query only) gives the stimulation schedules as CSV
        (`time_s`, then `C.pulse_width_us` or `C.current_ma` per channel `C`; one row per
        update), what a stimulator is sent. The numbers are the JSON's, written with the same
        shortest round-trip text. A sweep's job (`POST /v1/sweeps`) has its summary
        (`sweep-summary.schema.json`) as JSON or, with `text/csv` / `?format=csv`, one row per
        variant; `.sto` and `schedule` are its variants' (`409` by `?format=`, `406` by
        `Accept`).
      parameters:
        - $ref: '#/components/parameters/ResultFormat'
        - $ref: '#/components/parameters/ResultAccept'
      responses:
        '200':
          description: |
            The result. CSV and `.sto`, and any answer to `?format=`, are downloads
            (`Content-Disposition: attachment; filename="ID.csv"`, `.sto`, `.json`,
            `.schedule.csv`).
          headers:
            Content-Disposition:
              description: '`attachment; filename="ID.FORMAT"` for CSV, `.sto` and `?format=`.'
              schema: {type: string, pattern: '^attachment; filename="[0-9a-f]{32}\.(json|csv|sto|schedule\.csv)"$'}
            Vary:
              description: '`Accept`: the representation depends on it.'
              schema: {type: string, const: Accept}
          content:
            application/json:
              schema:
                oneOf:
                  - $ref: './schemas/result.schema.json'
                  - $ref: './schemas/sweep-summary.schema.json'
            text/csv:
              schema:
                type: string
                description: |
                  A header row of column names (units in the names), then one row per sample
                  (for `?format=schedule`: one row per stimulator update); a sweep's: one row
                  per variant (docs/api.md, "Sweeps").
            application/vnd.opensim.sto:
              schema:
                type: string
                description: |
                  `myoshare_excitations_and_states`, `version=1`, `nRows=N`, `nColumns=M`,
                  `inDegrees=no`, `endheader`, the tab-separated labels (`time` first), then N
                  rows of M tab-separated numbers.
        '400':
          description: '`format` is not `json`, `csv`, `sto` or `schedule`.'
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '406':
          description: |
            No representation matches `Accept` (`text/html`, or every offer at `q=0`); use
            one of the three, or `?format=`.
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '409':
          description: |
            The job has no result (yet): it is queued or running, or it ended without one
            (failed, or cancelled before a result); or `?format=schedule` of a result without
            stimulation schedules (no muscle of the request has a channel). `detail` says
            which.
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    head:
      tags: [jobs]
      operationId: headJobResult
      summary: Whether a job's result can be read, and as what
      description: '`GET /v1/jobs/{id}/result` without the body: the status and headers only.'
      parameters:
        - $ref: '#/components/parameters/ResultFormat'
        - $ref: '#/components/parameters/ResultAccept'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '400': {$ref: '#/components/responses/HeadProblem'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '404': {$ref: '#/components/responses/HeadProblem'}
        '406': {$ref: '#/components/responses/HeadProblem'}
        '409': {$ref: '#/components/responses/HeadProblem'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
    delete:
      tags: [not-allowed]
      operationId: deleteJobResultNotAllowed
      summary: A result cannot be deleted
      description: |
        A result is part of its job; retention deletes both (`DELETE /v1/jobs/{id}` cancels
        a job that has none yet). `405`, `Allow: GET, HEAD`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/sweeps:
    post:
      tags: [jobs]
      operationId: submitSweep
      summary: Submit a sweep (many variants of one request)
      description: |
        A sweep (docs/api.md, "Sweeps" and "Sweeps in the service"): a base request and the
        values to vary by JSON pointer (`sweep.schema.json`). Every variant is validated as
        `POST /v1/jobs` would validate it alone before anything is stored; one bad variant
        is `422` with the pointer of its value in the sweep. Accepted, the sweep is a job
        (`Location: /v1/jobs/{id}`): read, stream, cancel and fetch its result there, with the
        caller's token (another token's is `404`). When it starts, its variants are queued
        as jobs of their own, in order, at most two per worker unfinished at once, and run
        in parallel across the pool; the sweep's events tell each variant's start,
        progress and end (`variant_started`, `variant_progress`, `variant_finished`), then
        the summary (`sweep-summary.schema.json`) is its result, one row per variant in the
        request's order, each naming the variant's job. Durable like any job: after a
        restart no variant is lost or run twice. `DELETE /v1/jobs/{id}` cancels the sweep
        and every unfinished variant.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: As on `POST /v1/jobs`.
          schema:
            type: string
            minLength: 1
            maxLength: 255
            pattern: '^[ -~]+$'
      requestBody:
        required: true
        description: A sweep document, as `application/json`.
        content:
          application/json:
            schema:
              $ref: './schemas/sweep.schema.json'
            examples:
              table2:
                summary: "The paper's Table 2: one hold under three objectives (api/examples/sweeps/table2.json)"
                value:
                  base:
                    preset: elbow-flexors
                    objective: {kind: activation, exponent: 3}
                    horizon_s: 20
                    discretization: {method: collocation, intervals: 300}
                    initial_state: {kind: holding}
                  variants:
                    - {/objective/kind: activation}
                    - {/objective/kind: fatigue}
                    - {/objective/kind: static_activation}
              weights:
                summary: Two objectives at three weights (a grid)
                value:
                  base: {preset: elbow-flexors, objective: {kind: activation}, horizon_s: 5}
                  variants:
                    - {/objective/kind: activation}
                    - {/objective/kind: fatigue}
                  grid:
                    /load/weight_n: [80, 100, 118.78]
      responses:
        '200':
          description: |
            An idempotent replay: the `Idempotency-Key` and the sweep match an earlier
            submission; nothing was created. The body is that sweep's job document.
          headers:
            Location:
              $ref: '#/components/headers/Location'
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '202':
          description: Queued (the sweep's job committed to the job store).
          headers:
            Location:
              $ref: '#/components/headers/Location'
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/submitted'
        '400':
          description: |
            The body is not well-formed JSON (`type` urn:myoshare:problem:parse), the
            Content-Length is invalid, the transfer encoding is not supported, or the
            `Idempotency-Key` is invalid.
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/AfterJobNotFound'}
        '409': {$ref: '#/components/responses/AfterJobUnfinished'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413':
          description: |
            The body is larger than `--max-body-bytes` (refused before it is read), or the
            sweep has more variants than `--max-variants` (default 100, at most 1000;
            pointer `/grid`, or `/variants` when the list alone is too long) or its grid more
            than 16 axes (pointer `/grid`); `type` urn:myoshare:problem:limit. Nothing was
            stored.
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '422':
          description: |
            A variant (or the sweep's shape) failed validation: one `errors` entry per bad
            place, its pointer into the sweep document (`/variants/2/~1load~1weight_n`,
            `/grid/~1load~1weight_n/1`, `/base/horizon_s`), its message naming the variant and
            the request field. Nothing was stored. Or the `Idempotency-Key` was used before
            with another body.
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '431': {$ref: '#/components/responses/HeaderFieldsTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      tags: [not-allowed]
      operationId: getSweepsNotAllowed
      summary: Sweeps are read as jobs
      description: |
        A sweep is a job: `GET /v1/jobs` lists sweeps with the other jobs, `GET /v1/jobs/{id}`
        reads one. `405`, `Allow: POST`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/solve:
    post:
      tags: [jobs]
      operationId: solve
      summary: Submit a job and stream it
      description: |
        `POST /v1/jobs` and `GET /v1/jobs/{id}/events` in one request, for curl:

            curl -N --json @job.json http://127.0.0.1:8080/v1/solve

        The answer is `200` with the event stream (NDJSON, or SSE with
        `Accept: text/event-stream`); the first event (`queued`) names the job, which can
        also be read later at the `Location`. The job's outcome is in the final event, not
        in the HTTP status. A client that leaves before the final event cancels the job.
        `Idempotency-Key` is not read here. The stream takes one of the client's
        `--max-streams-per-client` slots.
      parameters:
        - $ref: '#/components/parameters/StreamAccept'
      requestBody:
        $ref: '#/components/requestBodies/Job'
      responses:
        '200':
          description: The job's events, as for `GET /v1/jobs/{id}/events`.
          headers:
            Location:
              $ref: '#/components/headers/Location'
          content:
            application/x-ndjson:
              schema:
                $ref: '#/components/schemas/EventLines'
            text/event-stream:
              schema:
                $ref: '#/components/schemas/EventBlocks'
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/ContentTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '404': {$ref: '#/components/responses/AfterJobNotFound'}
        '409': {$ref: '#/components/responses/AfterJobUnfinished'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '431': {$ref: '#/components/responses/HeaderFieldsTooLarge'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      tags: [not-allowed]
      operationId: getSolveNotAllowed
      summary: A solve needs a request body
      description: '`POST` the request. `405`, `Allow: POST`.'
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /v1/presets:
    get:
      tags: [reference]
      operationId: listPresets
      summary: List the muscle presets
      description: The built-in muscle sets and limbs a request can name with `preset`.
      responses:
        '200':
          description: The presets.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/presets'
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
    head:
      tags: [reference]
      operationId: headPresets
      summary: The presets' headers
      description: '`GET /v1/presets` without the body.'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
    post:
      tags: [not-allowed]
      operationId: postPresetsNotAllowed
      summary: Presets are built in
      description: |
        A muscle set of one's own goes in the request (`muscles`). `405`, `Allow: GET, HEAD`.
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /livez:
    get:
      tags: [operations]
      operationId: livez
      summary: Liveness
      description: |
        `200` whenever the daemon answers HTTP at all, draining or not. Needs no token and
        counts against no rate limit.
      security: []
      responses:
        '200':
          description: Alive.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/livez'
    head:
      tags: [operations]
      operationId: headLivez
      summary: Liveness, headers only
      description: '`GET /livez` without the body.'
      security: []
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
    post:
      tags: [not-allowed]
      operationId: postLivezNotAllowed
      summary: Liveness is read only
      description: '`405`, `Allow: GET, HEAD`. Needs no token, as `GET /livez`.'
      security: []
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}

  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: Readiness
      description: |
        `200` when at least one worker process is ready and the daemon is not draining;
        `503` while starting (no worker has said hello yet; `Retry-After: 1`) and after
        SIGTERM.
      responses:
        '200':
          description: Ready to take jobs.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/readyz'
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '503':
          $ref: '#/components/responses/NotReady'
    head:
      tags: [operations]
      operationId: headReadyz
      summary: Readiness, headers only
      description: '`GET /readyz` without the body: `200` or `503`.'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
        '503': {$ref: '#/components/responses/HeadProblem'}
    post:
      tags: [not-allowed]
      operationId: postReadyzNotAllowed
      summary: Readiness is read only
      description: '`405`, `Allow: GET, HEAD`.'
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics
      description: |
        Text exposition format 0.0.4: jobs by status, submissions and rejections, failures by
        reason, queue depth and capacity, workers configured/alive/ready/busy and their
        restarts by reason, a solve-time histogram, HTTP requests by status code, open
        connections and streams. Every metric is listed in docs/operations.md.
      responses:
        '200':
          description: The metrics.
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403':
          description: |
            The metrics show every client's activity, so they have their own rule: with
            `--metrics-token FILE` only a token of that file reads them (a client's token is
            `403`); without it, a daemon with `--auth-tokens` serves them to loopback clients
            only (docs/security.md).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '500': {$ref: '#/components/responses/Internal'}
    head:
      tags: [operations]
      operationId: headMetrics
      summary: Metrics, headers only
      description: '`GET /metrics` without the body.'
      responses:
        '200': {$ref: '#/components/responses/HeadOk'}
        '401': {$ref: '#/components/responses/HeadUnauthorized'}
        '403': {$ref: '#/components/responses/HeadProblem'}
        '429': {$ref: '#/components/responses/HeadTooManyRequests'}
        '500': {$ref: '#/components/responses/HeadProblem'}
    post:
      tags: [not-allowed]
      operationId: postMetricsNotAllowed
      summary: Metrics are read only
      description: '`405`, `Allow: GET, HEAD`.'
      responses:
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: |
        A token from the daemon's `--auth-tokens` file (opaque: any 1 to 512 visible ASCII
        characters; `openssl rand -hex 32` makes a good one). The daemon compares SHA-256
        digests in constant time and never logs tokens.
  parameters:
    JobId:
      name: id
      in: path
      required: true
      description: |
        The job's id (from the `202` answer or the `queued` event): 128 random bits as 32
        lowercase hex digits. Anything else in its place is an unknown path (`404`).
      schema:
        $ref: './schemas/service.schema.json#/$defs/job_id'
      example: 3f9c2a7e5b1d4c8e9a0b6d2f7e1c5a93
    After:
      name: after
      in: query
      description: Resume after this sequence number (only events with a larger `seq`).
      schema: {type: integer, minimum: 0}
      example: 42
    LastEventId:
      name: Last-Event-ID
      in: header
      description: SSE resume, the same as `after` (`after` wins when both are given).
      schema: {type: string, pattern: '^[0-9]+$'}
      example: '42'
    ResultFormat:
      name: format
      in: query
      description: |
        The representation, whatever `Accept` says (for download links); `schedule` (the
        stimulation schedules as CSV) only this way.
      schema: {type: string, enum: [json, csv, sto, schedule]}
      example: csv
    ResultAccept:
      name: Accept
      in: header
      description: |
        `application/json` (default), `text/csv` or `application/vnd.opensim.sto`, with
        `q` values; wildcards as RFC 9110 §12.5.1.
      schema: {type: string}
      example: text/csv
    StreamAccept:
      name: Accept
      in: header
      description: |
        `text/event-stream` for SSE (unless with `q=0`); anything else, or none, gives
        NDJSON.
      schema: {type: string}
      example: text/event-stream
  requestBodies:
    Job:
      required: true
      description: |
        A job request (`request.schema.json`; every field and default in docs/api.md), as
        `application/json` (see the `415` answer for other media types).
      content:
        application/json:
          schema:
            $ref: './schemas/request.schema.json'
          examples:
            preset:
              summary: The paper's fatigue scenario,, by its preset
              value:
                preset: elbow-flexors
                objective: {kind: fatigue}
                horizon_s: 20
            quick:
              summary: A short activation hold on a coarse grid
              value:
                preset: elbow-flexors
                objective: {kind: activation}
                horizon_s: 5
                discretization: {intervals: 50}
            duty-cycle:
              summary: "A task profile: 5 s on, 5 s off, the fatigue objective over 30 s (api/examples/duty-cycle.json)"
              value:
                preset: elbow-flexors
                load:
                  profile:
                    phases:
                      - {duration_s: 5, fraction: 1}
                      - {duration_s: 5, fraction: 0}
                    repeat: true
                objective: {kind: fatigue}
                horizon_s: 30
                discretization: {intervals: 300}
            posture:
              summary: "Moment arms as polynomials in the elbow angle (docs/model.md, 'Moment arms and posture'): the hold at 60 deg"
              value:
                muscles:
                  - name: BIC
                    f0max_n: 849.29
                    moment_arm_m: {coefficients_m: [0.0483, 1.1e-4, -1.2e-5], angle_unit: deg, origin: 90, range: [30, 150]}
                  - name: BRA
                    f0max_n: 583.76
                    moment_arm_m: {coefficients_m: [0.0303, 6.0e-5, -4.0e-6], angle_unit: deg, origin: 90, range: [30, 150]}
                load: {elbow_angle_deg: 60, weight_n: 80, com_distance_m: 0.279}
                objective: {kind: activation}
                horizon_s: 10
            paper-fatigue:
              summary: The paper's fatigue simulation with every field given (api/examples/paper-fatigue.json)
              value:
                muscles:
                  - name: BIC
                    f0max_n: 849.29
                    moment_arm_m: 0.0483
                    fibre_length_norm: 1
                    fibre_velocity_norm: 0
                    fatigue: {kf: 0.016, kr: 0.0024, ld: 60, lr: 60}
                    recruitment: {order: normal, a: 0.5, b: 0.5}
                  - name: BRA
                    f0max_n: 583.76
                    moment_arm_m: 0.0303
                    fibre_length_norm: 1
                    fibre_velocity_norm: 0
                    fatigue: {kf: 0.016, kr: 0.0024, ld: 60, lr: 60}
                    recruitment: {order: normal, a: 0.5, b: 0.5}
                  - name: BRD
                    f0max_n: 101.56
                    moment_arm_m: 0.0687
                    fibre_length_norm: 1
                    fibre_velocity_norm: 0
                    fatigue: {kf: 0.016, kr: 0.0024, ld: 60, lr: 60}
                    recruitment: {order: normal, a: 0.5, b: 0.5}
                load: {weight_n: 118.78, com_distance_m: 0.279, inertia_kgm2: 1.052, elbow_angle_deg: 90}
                objective: {kind: fatigue, exponent: 3}
                horizon_s: 20
                discretization: {method: collocation, intervals: 300}
                initial_state: {kind: holding}
  headers:
    Location:
      description: The job, `/v1/jobs/{id}`.
      schema:
        type: string
        pattern: '^/v1/jobs/[0-9a-f]{32}$'
      example: /v1/jobs/3f9c2a7e5b1d4c8e9a0b6d2f7e1c5a93
    RetryAfter:
      description: |
        Seconds until the next request would be taken; 1 for a stream beyond
        `--max-streams-per-client`.
      schema: {type: integer, minimum: 1}
    WWWAuthenticate:
      description: '`Bearer realm="myoshare"`, with `, error="invalid_token"` when a token was sent.'
      schema: {type: string}
  schemas:
    Problem:
      $ref: './schemas/problem.schema.json'
    EventLines:
      type: string
      description: |
        NDJSON: one JSON object a line, each an event (`service.schema.json#/$defs/event`)
        or a heartbeat (`#/$defs/heartbeat`). OpenAPI 3.1 cannot give a schema per line; the
        test suite checks every line against those schemas.
    EventBlocks:
      type: string
      description: |
        Server-Sent Events: blocks of `id: SEQ`, `event: TYPE`, `data: EVENT-JSON` (an
        event of `service.schema.json#/$defs/event`) and a blank line; heartbeats are
        comment lines (`:`).
  responses:
    Events:
      description: The stream. Each NDJSON line (or SSE data) is one event.
      content:
        application/x-ndjson:
          schema:
            $ref: '#/components/schemas/EventLines'
        text/event-stream:
          schema:
            $ref: '#/components/schemas/EventBlocks'
    BadResume:
      description: '`after` or `Last-Event-ID` is not a non-negative integer.'
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/Problem'
    BadRequest:
      description: |
        The body is not well-formed JSON (`type` urn:myoshare:problem:parse, the message
        gives the byte offset), the Content-Length is invalid, or the transfer encoding is
        not supported.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    HeaderFieldsTooLarge:
      description: |
        The request line and headers are larger than `--max-header-bytes` (default 32768):
        refused before anything else, nothing is accepted, and the connection is closed. (A
        head far larger than the limit, beyond the memory the daemon gives a connection, is
        refused by the HTTP library itself with its own HTML body.) Any request can get this
        answer; it is declared where it matters, on the submissions.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    LengthRequired:
      description: No Content-Length, or a chunked body.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    ContentTooLarge:
      description: The body is larger than `--max-body-bytes`; refused before it is read.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    UnsupportedMediaType:
      description: |
        The body's `Content-Type` is not `application/json` (pointer
        `/headers/Content-Type`); refused before it is read, nothing is accepted.
        `; charset=utf-8` and other parameters are fine, and a body without `Content-Type`
        is read as JSON; `application/x-www-form-urlencoded` (what `curl -d` sends: use
        `curl --json`), `text/plain`, `application/xml` and the `+json` types
        (`application/merge-patch+json`, ...) are not.
      headers:
        Accept-Post:
          description: The media type a `POST` here takes, `application/json`.
          schema: {type: string, const: application/json}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unprocessable:
      description: |
        The request failed validation: one `errors` entry per bad field with its JSON
        pointer (`type` urn:myoshare:problem:validation, or :limit for a configured limit).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    NotFound:
      description: |
        No job with this id that this client may see: it never existed, retention deleted it
        (`--retain-days`, `--retain-jobs`), or it belongs to another token (the same answer in
        all three cases).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    AfterJobNotFound:
      description: |
        `initial_state` is `{"kind": "after_job", "job": ID}` and ID names no job this client
        may see (unknown, deleted by retention, or another token's: the same answer, as for
        `GET /v1/jobs/{id}`); pointer `/initial_state/job`. Nothing is stored.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    AfterJobUnfinished:
      description: |
        `initial_state` is `{"kind": "after_job", "job": ID}` and that job has no final state:
        it is queued or running, or it ended without a result; pointer `/initial_state/job`.
        Nothing is stored.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    MethodNotAllowed:
      description: This path does not take this method.
      headers:
        Allow:
          description: |
            The methods the path takes: `POST`, `GET, HEAD`, `GET, HEAD, DELETE` or
            `GET, HEAD, POST`.
          required: true
          schema:
            type: string
            enum: ['POST', 'GET, HEAD', 'GET, HEAD, DELETE', 'GET, HEAD, POST']
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unauthorized:
      description: |
        No `Authorization: Bearer` token, another scheme, or a token that is not in the
        daemon's `--auth-tokens` file (only when the daemon runs with one).
      headers:
        WWW-Authenticate:
          $ref: '#/components/headers/WWWAuthenticate'
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    TooManyRequests:
      description: |
        This client (its token, or its address without tokens) sent more than
        `--rate-limit` requests a second beyond a burst of `--rate-burst`, or, for a stream,
        has `--max-streams-per-client` streams open already.
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Internal:
      description: A fault of the daemon (out of memory).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unavailable:
      description: |
        The queue is full (`--queue-size`): retry after `Retry-After` seconds (an estimate
        from recent solve times); or the daemon is draining after SIGTERM; or the job store
        could not commit the job (disk full, I/O error: `Retry-After: 5`) — nothing was
        accepted.
      headers:
        Retry-After:
          description: Seconds, when the queue is full or the store failed.
          schema: {type: integer, minimum: 1}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    NotReady:
      description: 'Starting (with `Retry-After: 1`) or draining.'
      headers:
        Retry-After:
          description: While starting, 1.
          schema: {type: integer, minimum: 1}
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/Problem'
    # HEAD: the headers of the GET answer, never a body
    HeadOk:
      description: |
        What `GET` would answer, without the body: its `Content-Type` and, for a document,
        its `Content-Length`.
    HeadProblem:
      description: |
        The status `GET` would have (see there), with the problem document's headers and no
        body.
    HeadUnauthorized:
      description: As `401` for `GET`, without the body.
      headers:
        WWW-Authenticate:
          $ref: '#/components/headers/WWWAuthenticate'
    HeadTooManyRequests:
      description: As `429` for `GET`, without the body.
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
