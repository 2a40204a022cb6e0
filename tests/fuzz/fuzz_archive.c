/*
 * fuzz_archive: arbitrary bytes as a bundle body, through archive_open and
 * the extraction of every entry, as POST /v1/bundles reads them (without the
 * cache: which content path each name maps to is checked too). Only
 * crashes, sanitizer reports and leaks count as failures; refusing the input
 * is the expected outcome. Built with libFuzzer by `make fuzz`, and replayed
 * over the seed corpus (archives by Info-ZIP and GNU tar) by
 * tests/fuzz/replay.c in `make test`.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "archive.h"
#include "bundle.h"

/* Small caps keep each run fast; the bounds' logic is the same at any size. */
#define FUZZ_MAX_ENTRIES     64
#define FUZZ_MAX_INFLATED    ((size_t)1 << 20)
#define FUZZ_MAX_ENTRY_BYTES ((uint64_t)1 << 20)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct err err;
    struct archive *archive = NULL;
    err_init(&err);
    if (archive_open(data, size, FUZZ_MAX_ENTRIES, FUZZ_MAX_INFLATED, &archive, &err) == 0) {
        if (archive->count > FUZZ_MAX_ENTRIES)
            abort();
        for (size_t i = 0; i < archive->count; i++) {
            const struct archive_entry *entry = &archive->entries[i];
            /* The index may only name bytes inside the archive. */
            if (entry->data_offset > archive->data_len ||
                entry->stored_size > archive->data_len - entry->data_offset)
                abort();
            char *path = NULL;
            err_clear(&err);
            if (bundle_content_path(entry->name, entry->name_len, &path, &err) == 0 &&
                (path == NULL || path[0] != '/' || strstr(path, "/../") != NULL))
                abort();
            free(path);
            if (entry->type != ARCHIVE_FILE || entry->size > FUZZ_MAX_ENTRY_BYTES)
                continue;
            unsigned char *bytes = NULL;
            size_t len = 0;
            err_clear(&err);
            if (archive_extract(archive, i, &bytes, &len, &err) == 0 &&
                (len != entry->size || bytes[len] != '\0'))
                abort();
            free(bytes);
        }
    }
    archive_free(archive);
    err_free(&err);
    return 0;
}
