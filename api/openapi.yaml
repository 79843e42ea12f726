openapi: 3.1.0
info:
  title: myoshare
  version: 0.1.0
  summary: Muscle force-sharing with a fatigue model, solved as a service.
  description: |
    `myoshared` takes JSON jobs — a muscle set (or a preset), a load, an objective and a
    horizon — queues them, solves them with Ipopt in a pool of worker processes and streams
    the progress and the result back.

    * Every request and response body is JSON, except `/metrics` (Prometheus text) and the
      event streams (NDJSON or Server-Sent Events).
    * Every 4xx and 5xx answer is an RFC 9457 problem document
      (`application/problem+json`, `problem.schema.json`); validation failures list one
      `{pointer, message}` per bad field, the pointer being the RFC 6901 path in the request.
    * A method a path does not support is answered `405` with an `Allow` header; an unknown
      path `404`.
    * Bodies of `POST` requests need a `Content-Length` (at most `--max-body-bytes`); chunked
      uploads are answered `411`.
    * Jobs live in memory: a finished job can be read until more than `--max-jobs` finished
      jobs are kept, then the oldest is forgotten (`404`).
    * Access control (docs/security.md): a daemon started with `--auth-tokens` needs
      `Authorization: Bearer TOKEN` on every endpoint but `/livez` (`401` with
      `WWW-Authenticate: Bearer realm="myoshare"` otherwise, plus `error="invalid_token"`
      when the token is not known). A job belongs to the token that created it: any other
      token gets `404` for it, exactly as for a job that does not exist (not `403`: job ids
      cannot be probed). Without `--auth-tokens` the daemon listens on loopback only and
      asks for nothing. TLS: `--tls-cert`/`--tls-key`, or a proxy in front.
    * Limits against abuse: per client (token, or address without tokens) at most
      `--rate-limit` requests a second with bursts of `--rate-burst`, and
      `--max-streams-per-client` open event streams, beyond which the answer is `429` with
      `Retry-After`; per job `--max-muscles`, `--max-intervals`, `--max-horizon-s`,
      `--max-time-limit-s` (`422` with the pointer of the field); a request head larger than
      `--max-header-bytes` is answered `431` by the HTTP library itself (not a problem
      document); a request must arrive whole within `--connection-timeout-s`.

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
        required: true
        content:
          application/json:
            schema:
              $ref: './schemas/request.schema.json'
            examples:
              fatigue:
                summary: The paper's fatigue scenario
                value:
                  preset: elbow-flexors
                  objective: {kind: fatigue}
                  horizon_s: 20
      responses:
        '200':
          description: |
            An idempotent replay: the `Idempotency-Key` and the request match an earlier
            submission; nothing was created. The body is that job's current document.
          headers:
            Location:
              description: The job made by the first submission, `/v1/jobs/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '202':
          description: Queued (committed to the job store).
          headers:
            Location:
              description: The job, `/v1/jobs/{id}`.
              schema: {type: string}
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/submitted'
        '400': {$ref: '#/components/responses/BadRequest'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/ContentTooLarge'}
        '422':
          description: |
            The request failed validation (one `errors` entry per bad field with its JSON
            pointer), or the `Idempotency-Key` was used before with another request (pointer
            `/headers/Idempotency-Key`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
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
        result (`result.schema.json`); `error` says why a failed job failed. `HEAD` gives the
        same headers without the body.
      responses:
        '200':
          description: The job.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/job'
        '404': {$ref: '#/components/responses/NotFound'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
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
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The job has already succeeded or failed.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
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

        * NDJSON (the default): one event object per line; while nothing happens for
          `--heartbeat-s`, a `{"type":"heartbeat"}` line (not an event: no `seq`).
        * Server-Sent Events (`Accept: text/event-stream`): `id:` is `seq`, `event:` is the
          type, `data:` the event object on one line; heartbeats are comment lines. A
          reconnecting EventSource sends `Last-Event-ID` and resumes; once the job is
          finished and nothing follows, the answer is `204`, which stops it.

        Beyond `--max-events` iteration events per job, the log keeps every 2nd, then 4th,
        ... iteration (so it still spans the whole solve); a client following live sees them
        all. The queued, started and final events are never dropped. Leaving the stream does
        not affect the job.
      parameters:
        - name: after
          in: query
          description: Resume after this sequence number (only events with a larger `seq`).
          schema: {type: integer, minimum: 0}
        - name: Last-Event-ID
          in: header
          description: SSE resume, the same as `after` (`after` wins when both are given).
          schema: {type: string, pattern: '^[0-9]+$'}
        - name: Accept
          in: header
          description: '`text/event-stream` for SSE; anything else gives NDJSON.'
          schema: {type: string}
      responses:
        '200':
          description: The stream. Each NDJSON line (or SSE data) is one event.
          content:
            application/x-ndjson:
              schema:
                $ref: './schemas/service.schema.json#/$defs/event'
            text/event-stream:
              schema:
                type: string
                description: 'Blocks of `id: SEQ`, `event: TYPE`, `data: EVENT-JSON`, a blank line.'
        '204':
          description: SSE only, the job is finished and no event follows `Last-Event-ID`/`after`.
        '400':
          description: '`after` or `Last-Event-ID` is not a non-negative integer.'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404': {$ref: '#/components/responses/NotFound'}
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
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: './schemas/request.schema.json'
      responses:
        '200':
          description: The job's events, as for `GET /v1/jobs/{id}/events`.
          headers:
            Location:
              description: The job, `/v1/jobs/{id}`.
              schema: {type: string}
          content:
            application/x-ndjson:
              schema:
                $ref: './schemas/service.schema.json#/$defs/event'
            text/event-stream:
              schema: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/ContentTooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '500': {$ref: '#/components/responses/Internal'}
        '503': {$ref: '#/components/responses/Unavailable'}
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

  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: Readiness
      description: |
        `200` when at least one worker process is ready and the daemon is not draining;
        `503` while starting (no worker has said hello yet) and after SIGTERM.
      responses:
        '200':
          description: Ready to take jobs.
          content:
            application/json:
              schema:
                $ref: './schemas/service.schema.json#/$defs/readyz'
        '503':
          description: Starting or draining.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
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
      description: The job's id (from the `202` answer or the `queued` event).
      schema:
        $ref: './schemas/service.schema.json#/$defs/job_id'
  schemas:
    Problem:
      $ref: './schemas/problem.schema.json'
  responses:
    BadRequest:
      description: |
        The body is not well-formed JSON (`type` urn:myoshare:problem:parse, the message
        gives the byte offset), the Content-Length is invalid, or the transfer encoding is
        not supported.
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
    Unauthorized:
      description: |
        No `Authorization: Bearer` token, another scheme, or a token that is not in the
        daemon's `--auth-tokens` file (only when the daemon runs with one).
      headers:
        WWW-Authenticate:
          description: '`Bearer realm="myoshare"`, with `, error="invalid_token"` when a token was sent.'
          schema: {type: string}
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
          description: Seconds until the next request would be taken.
          schema: {type: integer, minimum: 1}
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
