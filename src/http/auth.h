/* src/http/auth.h — access control of myoshared: bearer tokens and per-client limits.
 *
 * Ownership: struct myo_auth owns its token set (SHA-256 digests only: a plaintext token read
 * from the file is hashed at once and its text forgotten). struct myo_clients owns its table
 * of per-client counters. Both are thread-safe. Nothing here logs a token or its digest.
 *
 * A client is identified by a key: the owner (the lowercase hex SHA-256 of its token) with
 * authentication, its IP address without.
 */
#ifndef MYO_HTTP_AUTH_H
#define MYO_HTTP_AUTH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "myoshare/status.h"

#define MYO_SHA256_LEN 32
#define MYO_OWNER_LEN 64 /* lowercase hex of a SHA-256 digest */

/** SHA-256 of len bytes (GnuTLS). */
void myo_sha256(const void *data, size_t len, uint8_t out[MYO_SHA256_LEN]);
/** Lowercase hex of a digest into out (MYO_OWNER_LEN + 1 bytes). */
void myo_sha256_hex(const uint8_t digest[MYO_SHA256_LEN], char out[MYO_OWNER_LEN + 1]);

struct myo_auth;

/** Reads the token file: one token per line, "sha256:<64 hex digits>" for a hashed one, blank
 *  lines and lines starting with '#' ignored, surrounding blanks trimmed. A token is 1 to 512
 *  visible ASCII characters (RFC 6750 token68 in practice). A file with no token, an unreadable
 *  file or a malformed line (reported by number, never by content) is an error. */
enum myo_status myo_auth_new(const char *path, struct myo_auth **out, struct myo_error *err);
/** Reads the file again: on success the new set replaces the old one (*count = its size); on
 *  any error the old set stays in force. */
enum myo_status myo_auth_reload(struct myo_auth *auth, int *count, struct myo_error *err);
int myo_auth_count(struct myo_auth *auth);
/** Whether token (len bytes) is in the set, in time independent of which entry (if any)
 *  matches: its SHA-256 is compared with every entry, every byte. On a match owner gets the
 *  hex digest (the job owner). */
bool myo_auth_check(struct myo_auth *auth, const char *token, size_t len,
                    char owner[MYO_OWNER_LEN + 1]);
void myo_auth_free(struct myo_auth *auth); /* NULL is fine */

/* ---- per-client limits: a token bucket of requests and a count of open streams ---- */

struct myo_clients_config {
    double rate;     /* requests per second refilled; 0 = no rate limit */
    double burst;    /* bucket size (requests at once after an idle spell) */
    int max_streams; /* open event streams per client; 0 = no limit */
};

struct myo_clients;

enum myo_status myo_clients_new(const struct myo_clients_config *cfg, struct myo_clients **out);
void myo_clients_free(struct myo_clients *clients); /* NULL is fine */
/** Takes one request from key's bucket at monotonic time now_s: true if there was one; false
 *  with *retry_after_s (>= 1, whole seconds) until the next one otherwise. */
bool myo_clients_take(struct myo_clients *clients, const char *key, double now_s,
                      int *retry_after_s);
/** Opens a stream for key: false when key has max_streams open already. */
bool myo_clients_stream_open(struct myo_clients *clients, const char *key);
void myo_clients_stream_close(struct myo_clients *clients, const char *key);

#endif
