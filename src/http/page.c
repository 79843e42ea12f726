/* src/http/page.c — the planning page's files: the embedded ones and the charting library read
 * from --asset-dir (see page.h).
 *
 * DESIGN: everything is read once, in myo_page_new() at start-up, into memory the page set
 * owns; requests only look files up (no file system access, no lock: the set never changes).
 * Only the library files named in LIBRARY are read, by their fixed names, so no part of a URL
 * ever reaches a path.
 */
#include "page.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef MYO_ASSET_DIR
#define MYO_ASSET_DIR "/usr/share/javascript/dygraphs"
#endif

#define LIBRARY_MAX_BYTES ((size_t)4 << 20)

/* Debian's libjs-dygraphs 2.2.1: the minified script and its style sheet */
static const struct {
    const char *file, *path, *type;
} LIBRARY[] = {
    {"dygraph.min.js", "/lib/dygraph.min.js", "text/javascript; charset=utf-8"},
    {"dygraph.min.css", "/lib/dygraph.min.css", "text/css; charset=utf-8"},
};
#define LIBRARY_COUNT (sizeof LIBRARY / sizeof LIBRARY[0])

struct myo_page {
    char *asset_dir;
    struct myo_page_file *files;
    size_t count;
    unsigned char *library[LIBRARY_COUNT];
};

static unsigned char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    unsigned char *buf = malloc(LIBRARY_MAX_BYTES + 1);
    size_t n = buf != NULL ? fread(buf, 1, LIBRARY_MAX_BYTES + 1, f) : 0;
    bool bad = ferror(f) != 0;
    fclose(f);
    if (buf == NULL || bad || n == 0 || n > LIBRARY_MAX_BYTES) {
        free(buf);
        return NULL;
    }
    *len = n;
    return buf;
}

enum myo_status myo_page_new(const char *asset_dir, struct myo_page **out, const char **missing,
                             struct myo_error *err)
{
    *missing = NULL;
    struct myo_page *p = calloc(1, sizeof *p);
    if (p != NULL) {
        p->asset_dir = strdup(asset_dir != NULL ? asset_dir : MYO_ASSET_DIR);
        p->files = calloc(myo_page_embedded_count + LIBRARY_COUNT, sizeof *p->files);
    }
    if (p == NULL || p->asset_dir == NULL || p->files == NULL) {
        myo_page_free(p);
        return myo_error_set(err, MYO_E_NOMEM, "", "out of memory");
    }
    for (size_t i = 0; i < myo_page_embedded_count; i++) {
        const struct myo_page_embedded *e = &myo_page_embedded[i];
        p->files[p->count++] =
            (struct myo_page_file){e->path, e->type, e->data, e->len, strcmp(e->path, "/") == 0};
    }
    for (size_t i = 0; i < LIBRARY_COUNT; i++) {
        char path[4096];
        size_t len = 0;
        if (snprintf(path, sizeof path, "%s/%s", p->asset_dir, LIBRARY[i].file) < (int)sizeof path)
            p->library[i] = read_file(path, &len);
        if (p->library[i] == NULL) {
            if (*missing == NULL)
                *missing = LIBRARY[i].file;
            continue;
        }
        p->files[p->count++] =
            (struct myo_page_file){LIBRARY[i].path, LIBRARY[i].type, p->library[i], len, false};
    }
    *out = p;
    return MYO_OK;
}

void myo_page_free(struct myo_page *p)
{
    if (p == NULL)
        return;
    for (size_t i = 0; i < LIBRARY_COUNT; i++)
        free(p->library[i]);
    free(p->files);
    free(p->asset_dir);
    free(p);
}

const struct myo_page_file *myo_page_find(const struct myo_page *p, const char *url)
{
    if (strcmp(url, "/index.html") == 0)
        url = "/";
    for (size_t i = 0; i < p->count; i++)
        if (strcmp(p->files[i].path, url) == 0)
            return &p->files[i];
    return NULL;
}

const char *myo_page_asset_dir(const struct myo_page *p)
{
    return p->asset_dir;
}

size_t myo_page_bytes(const struct myo_page *p)
{
    size_t n = 0;
    for (size_t i = 0; i < p->count; i++)
        n += p->files[i].len;
    return n;
}
