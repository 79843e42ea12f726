/* src/http/auth.c — bearer tokens and per-client limits (see auth.h).
 *
 * DESIGN: the token set is an array of SHA-256 digests behind a mutex; a reload builds a new
 * array and swaps it in, so a bad file never leaves a half-read set. A presented token is
 * hashed and compared with every digest by a loop that ORs byte differences and visits every
 * entry whatever it finds, so the time taken does not tell which entry matched, or how many
 * leading bytes did. (Comparing digests rather than the tokens themselves also hides the
 * token's length.) SHA-256 comes from GnuTLS, which libmicrohttpd links already.
 *
 * The client table is a chained hash of keys (owner digest or IP address) with a token bucket
 * and an open-stream count each. It is bounded: when it holds MAX_CLIENTS keys, the idle ones
 * (bucket full again, no stream open) are swept out; if none is idle, a new key is let through
 * untracked for rate (fail open: a flood of addresses must not lock out real clients) and
 * refused for streams (fail closed: those hold threads).
 */
#include "auth.h"

#include <ctype.h>
#include <errno.h>
#include <gnutls/crypto.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define TOKEN_MAX 512
#define LINE_MAX_BYTES 4096
#define CLIENT_BUCKETS 1024
#define MAX_CLIENTS 65536
#define KEY_MAX 72

void myo_sha256(const void *data, size_t len, uint8_t out[MYO_SHA256_LEN])
{
    if (gnutls_hash_fast(GNUTLS_DIG_SHA256, data, len, out) != 0)
        abort(); /* SHA-256 is always there in GnuTLS: failing here would be a broken install */
}

void myo_sha256_hex(const uint8_t d[MYO_SHA256_LEN], char out[MYO_OWNER_LEN + 1])
{
    static const char hex[] = "0123456789abcdef";
    for (int i = 0; i < MYO_SHA256_LEN; i++) {
        out[2 * i] = hex[d[i] >> 4];
        out[2 * i + 1] = hex[d[i] & 15];
    }
    out[MYO_OWNER_LEN] = '\0';
}

/* ---- the token set ---- */

struct myo_auth {
    pthread_mutex_t lock;
    char *path;
    uint8_t (*digests)[MYO_SHA256_LEN];
    int count;
};

static int hexval(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* Reads path into a new digest array. */
static enum myo_status load(const char *path, uint8_t (**out)[MYO_SHA256_LEN], int *count,
                            struct myo_error *err)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return myo_error_set(err, MYO_E_INVALID, "", "cannot read the token file %s: %s", path,
                             strerror(errno));
    uint8_t(*d)[MYO_SHA256_LEN] = NULL;
    int n = 0, cap = 0, lineno = 0;
    enum myo_status st = MYO_OK;
    char line[LINE_MAX_BYTES];
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n' && !feof(f)) {
            st = myo_error_set(err, MYO_E_INVALID, "", "%s line %d: longer than %d bytes", path,
                               lineno, LINE_MAX_BYTES - 2);
            break;
        }
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        len = strlen(p);
        while (len > 0 && (p[len - 1] == '\n' || p[len - 1] == '\r' || p[len - 1] == ' ' ||
                           p[len - 1] == '\t'))
            p[--len] = '\0';
        if (len == 0 || p[0] == '#')
            continue;
        uint8_t digest[MYO_SHA256_LEN];
        bool ok = true;
        for (size_t i = 0; i < len; i++)
            ok = ok && p[i] > 0x20 && p[i] < 0x7f;
        if (!ok || len > TOKEN_MAX) {
            st = myo_error_set(err, MYO_E_INVALID, "",
                               "%s line %d: a token is 1 to %d visible ASCII characters, "
                               "without blanks",
                               path, lineno, TOKEN_MAX);
            break;
        }
        if (strncmp(p, "sha256:", 7) == 0) {
            if (len != 7 + 2 * MYO_SHA256_LEN) {
                st = myo_error_set(err, MYO_E_INVALID, "",
                                   "%s line %d: sha256: must be followed by 64 hex digits", path,
                                   lineno);
                break;
            }
            for (int i = 0; i < MYO_SHA256_LEN && ok; i++) {
                int hi = hexval((unsigned char)p[7 + 2 * i]);
                int lo = hexval((unsigned char)p[8 + 2 * i]);
                ok = hi >= 0 && lo >= 0;
                digest[i] = (uint8_t)(hi << 4 | (lo & 15));
            }
            if (!ok) {
                st = myo_error_set(err, MYO_E_INVALID, "",
                                   "%s line %d: sha256: must be followed by 64 hex digits", path,
                                   lineno);
                break;
            }
        } else {
            myo_sha256(p, len, digest);
        }
        memset(line, 0, sizeof line); /* the plaintext token is not kept */
        if (n == cap) {
            int nc = cap == 0 ? 16 : cap * 2;
            uint8_t(*nd)[MYO_SHA256_LEN] = realloc(d, (size_t)nc * sizeof *d);
            if (nd == NULL) {
                st = myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
                break;
            }
            d = nd;
            cap = nc;
        }
        memcpy(d[n++], digest, MYO_SHA256_LEN);
    }
    memset(line, 0, sizeof line);
    if (st == MYO_OK && ferror(f))
        st = myo_error_set(err, MYO_E_INVALID, "", "cannot read the token file %s: %s", path,
                           strerror(errno));
    fclose(f);
    if (st == MYO_OK && n == 0)
        st = myo_error_set(err, MYO_E_INVALID, "", "the token file %s holds no token", path);
    if (st != MYO_OK) {
        free(d);
        return st;
    }
    *out = d;
    *count = n;
    return MYO_OK;
}

enum myo_status myo_auth_new(const char *path, struct myo_auth **out, struct myo_error *err)
{
    struct myo_auth *a = calloc(1, sizeof *a);
    if (a == NULL || (a->path = strdup(path)) == NULL) {
        free(a);
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    }
    enum myo_status st = load(path, &a->digests, &a->count, err);
    if (st != MYO_OK) {
        free(a->path);
        free(a);
        return st;
    }
    pthread_mutex_init(&a->lock, NULL);
    *out = a;
    return MYO_OK;
}

enum myo_status myo_auth_reload(struct myo_auth *a, int *count, struct myo_error *err)
{
    uint8_t(*d)[MYO_SHA256_LEN] = NULL;
    int n = 0;
    enum myo_status st = load(a->path, &d, &n, err);
    if (st != MYO_OK)
        return st;
    pthread_mutex_lock(&a->lock);
    uint8_t(*old)[MYO_SHA256_LEN] = a->digests;
    int old_n = a->count;
    a->digests = d;
    a->count = n;
    pthread_mutex_unlock(&a->lock);
    memset(old, 0, (size_t)old_n * sizeof *old);
    free(old);
    *count = n;
    return MYO_OK;
}

int myo_auth_count(struct myo_auth *a)
{
    pthread_mutex_lock(&a->lock);
    int n = a->count;
    pthread_mutex_unlock(&a->lock);
    return n;
}

bool myo_auth_check(struct myo_auth *a, const char *token, size_t len,
                    char owner[MYO_OWNER_LEN + 1])
{
    uint8_t digest[MYO_SHA256_LEN];
    myo_sha256(token, len, digest);
    unsigned found = 0;
    pthread_mutex_lock(&a->lock);
    for (int i = 0; i < a->count; i++) {
        unsigned diff = 0;
        for (int k = 0; k < MYO_SHA256_LEN; k++)
            diff |= (unsigned)(a->digests[i][k] ^ digest[k]);
        found |= (unsigned)(diff == 0);
    }
    pthread_mutex_unlock(&a->lock);
    if (found)
        myo_sha256_hex(digest, owner);
    return found != 0;
}

void myo_auth_free(struct myo_auth *a)
{
    if (a == NULL)
        return;
    pthread_mutex_destroy(&a->lock);
    if (a->digests != NULL)
        memset(a->digests, 0, (size_t)a->count * sizeof *a->digests);
    free(a->digests);
    free(a->path);
    free(a);
}

/* ---- per-client limits ---- */

struct client {
    char key[KEY_MAX];
    double tokens, last;
    int streams;
    struct client *next;
};

struct myo_clients {
    pthread_mutex_t lock;
    struct myo_clients_config cfg;
    struct client *buckets[CLIENT_BUCKETS];
    int count;
};

enum myo_status myo_clients_new(const struct myo_clients_config *cfg, struct myo_clients **out)
{
    struct myo_clients *c = calloc(1, sizeof *c);
    if (c == NULL)
        return MYO_E_NOMEM;
    c->cfg = *cfg;
    pthread_mutex_init(&c->lock, NULL);
    *out = c;
    return MYO_OK;
}

void myo_clients_free(struct myo_clients *c)
{
    if (c == NULL)
        return;
    for (int i = 0; i < CLIENT_BUCKETS; i++) {
        struct client *e = c->buckets[i];
        while (e != NULL) {
            struct client *next = e->next;
            free(e);
            e = next;
        }
    }
    pthread_mutex_destroy(&c->lock);
    free(c);
}

static unsigned hash_key(const char *key)
{
    unsigned h = 2166136261u; /* FNV-1a */
    for (const char *p = key; *p != '\0'; p++)
        h = (h ^ (unsigned char)*p) * 16777619u;
    return h % CLIENT_BUCKETS;
}

static void refill(const struct myo_clients *c, struct client *e, double now)
{
    if (now > e->last) {
        e->tokens += (now - e->last) * c->cfg.rate;
        if (e->tokens > c->cfg.burst)
            e->tokens = c->cfg.burst;
        e->last = now;
    }
}

/* Drops the idle entries (lock held). */
static void sweep(struct myo_clients *c, double now)
{
    for (int i = 0; i < CLIENT_BUCKETS; i++) {
        struct client **p = &c->buckets[i];
        while (*p != NULL) {
            struct client *e = *p;
            if (c->cfg.rate > 0)
                refill(c, e, now);
            if (e->streams == 0 && (c->cfg.rate <= 0 || e->tokens >= c->cfg.burst)) {
                *p = e->next;
                free(e);
                c->count--;
            } else {
                p = &e->next;
            }
        }
    }
}

/* The entry of key, created if need be (lock held); NULL when the table is full. */
static struct client *lookup(struct myo_clients *c, const char *key, double now)
{
    unsigned h = hash_key(key);
    for (struct client *e = c->buckets[h]; e != NULL; e = e->next)
        if (strcmp(e->key, key) == 0)
            return e;
    if (c->count >= MAX_CLIENTS)
        sweep(c, now);
    if (c->count >= MAX_CLIENTS)
        return NULL;
    struct client *e = calloc(1, sizeof *e);
    if (e == NULL)
        return NULL;
    snprintf(e->key, sizeof e->key, "%s", key);
    e->tokens = c->cfg.burst;
    e->last = now;
    e->next = c->buckets[h];
    c->buckets[h] = e;
    c->count++;
    return e;
}

bool myo_clients_take(struct myo_clients *c, const char *key, double now, int *retry_after_s)
{
    if (c->cfg.rate <= 0)
        return true;
    pthread_mutex_lock(&c->lock);
    struct client *e = lookup(c, key, now);
    bool ok = true;
    if (e != NULL) {
        refill(c, e, now);
        if (e->tokens >= 1.0) {
            e->tokens -= 1.0;
        } else {
            ok = false;
            double wait = (1.0 - e->tokens) / c->cfg.rate;
            int s = (int)ceil(wait);
            *retry_after_s = s < 1 ? 1 : s;
        }
    }
    pthread_mutex_unlock(&c->lock);
    return ok;
}

bool myo_clients_stream_open(struct myo_clients *c, const char *key)
{
    pthread_mutex_lock(&c->lock);
    struct client *e = lookup(c, key, 0);
    bool ok = e != NULL && (c->cfg.max_streams <= 0 || e->streams < c->cfg.max_streams);
    if (ok)
        e->streams++;
    pthread_mutex_unlock(&c->lock);
    return ok;
}

void myo_clients_stream_close(struct myo_clients *c, const char *key)
{
    pthread_mutex_lock(&c->lock);
    unsigned h = hash_key(key);
    for (struct client *e = c->buckets[h]; e != NULL; e = e->next) {
        if (strcmp(e->key, key) == 0) {
            if (e->streams > 0)
                e->streams--;
            break;
        }
    }
    pthread_mutex_unlock(&c->lock);
}
