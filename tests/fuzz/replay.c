/* tests/fuzz/replay.c — feeds every file of a corpus directory to LLVMFuzzerTestOneInput, so
 * the committed corpus runs as an ordinary test (suite 'fuzz') without libFuzzer.
 */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        perror(path);
        return -1;
    }
    size_t cap = 4096, len = 0;
    uint8_t *buf = malloc(cap);
    int rc = 0;
    for (;;) {
        if (buf == NULL) {
            rc = -1;
            break;
        }
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0)
            break;
        if (len == cap) {
            uint8_t *b = realloc(buf, cap * 2);
            if (b == NULL)
                free(buf);
            buf = b;
            cap *= 2;
        }
    }
    if (rc == 0 && ferror(f)) {
        perror(path);
        rc = -1;
    }
    fclose(f);
    if (rc == 0) {
        /* an exact-size copy, so that ASan sees any read past the end */
        uint8_t *exact = malloc(len > 0 ? len : 1);
        if (exact == NULL) {
            rc = -1;
        } else {
            memcpy(exact, buf, len);
            LLVMFuzzerTestOneInput(exact, len);
            free(exact);
        }
    }
    free(buf);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
        return 99;
    }
    DIR *dir = opendir(argv[1]);
    if (dir == NULL) {
        perror(argv[1]);
        return 99;
    }
    int files = 0, failed = 0;
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
        char path[4096];
        struct stat st;
        snprintf(path, sizeof path, "%s/%s", argv[1], e->d_name);
        if (stat(path, &st) != 0 || !S_ISREG(st.st_mode))
            continue;
        if (replay_file(path) != 0)
            failed++;
        files++;
    }
    closedir(dir);
    printf("%d corpus files replayed, %d unreadable\n", files, failed);
    return files == 0 || failed > 0 ? 1 : 0;
}
