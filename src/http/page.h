/* src/http/page.h — the planning page (issue #20): the files myoshared serves at / and the
 * charting library beside them.
 *
 * The page's own files (src/http/page/: index.html, app.js, app.css) are compiled into the
 * daemon (embed.py writes them into a C array at build time), so that a daemon run from the
 * build tree, uninstalled, serves the very page of its source tree and an installed one needs
 * no data directory. The charting library (Debian's libjs-dygraphs) is another project's and
 * stays where its package installs it: read from --asset-dir when the daemon starts.
 *
 * Ownership: myo_page_new() copies what it reads; every file it lists is the page set's and
 * lives until myo_page_free(). Lookups return borrowed pointers.
 */
#ifndef MYO_HTTP_PAGE_H
#define MYO_HTTP_PAGE_H

#include <stdbool.h>
#include <stddef.h>

#include "myoshare/status.h"

/** One file compiled into the daemon (the array is embed.py's output). */
struct myo_page_embedded {
    const char *path; /* the URL path it is served at: "/", "/app.js", ... */
    const char *type; /* its Content-Type */
    const unsigned char *data;
    size_t len;
};
extern const struct myo_page_embedded myo_page_embedded[];
extern const size_t myo_page_embedded_count;

/** A file served as it is. */
struct myo_page_file {
    const char *path;
    const char *type;
    const unsigned char *data;
    size_t len;
    bool html; /* the page itself: gets the document-only security headers */
};

struct myo_page;

/** The embedded files and those of the charting library found in asset_dir (NULL: the
 *  default, MYO_ASSET_DIR). A library file that cannot be read is left out and named in
 *  *missing (a static string, or NULL when all were read): the API still works, the page
 *  says what is missing. */
enum myo_status myo_page_new(const char *asset_dir, struct myo_page **out, const char **missing,
                             struct myo_error *err);
void myo_page_free(struct myo_page *page); /* NULL is fine */
/** The file served at url, or NULL. */
const struct myo_page_file *myo_page_find(const struct myo_page *page, const char *url);
/** The directory the library was read from. */
const char *myo_page_asset_dir(const struct myo_page *page);
/** The page's files and the library together, in bytes (what a first load transfers). */
size_t myo_page_bytes(const struct myo_page *page);

#endif
