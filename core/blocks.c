/*
 * blocks: a chain of blocks, the newest first. A piece bigger than a
 * quarter block gets a block of its own, linked behind the current one so
 * that the current one keeps filling.
 */
#include "blocks.h"

#include <stdlib.h>
#include <string.h>

#define BLOCK_BYTES ((size_t)64 << 10)

struct block {
    struct block *next;
    size_t used, size;
    max_align_t data[];
};

void *blocks_alloc(struct blocks *blocks, size_t size, bool text)
{
    const size_t align = sizeof(max_align_t);
    struct block *b = blocks->head;
    if (b != NULL && !text)
        b->used = (b->used + align - 1) / align * align;
    if (b != NULL && b->used > b->size)
        b->used = b->size;
    if (b == NULL || b->size - b->used < size) {
        size_t bytes = size > BLOCK_BYTES / 4 ? size : BLOCK_BYTES;
        b = malloc(sizeof *b + bytes);
        if (b == NULL)
            return NULL;
        b->used = 0;
        b->size = bytes;
        if (bytes == BLOCK_BYTES || blocks->head == NULL) {
            b->next = blocks->head;
            blocks->head = b;
        } else {
            b->next = blocks->head->next;
            blocks->head->next = b;
        }
    }
    void *at = (char *)b->data + b->used;
    b->used += size;
    return at;
}

char *blocks_text(struct blocks *blocks, const char *text, bool *failed)
{
    if (text == NULL)
        return NULL;
    size_t len = strlen(text) + 1;
    char *copy = blocks_alloc(blocks, len, true);
    if (copy == NULL) {
        *failed = true;
        return NULL;
    }
    return memcpy(copy, text, len);
}

char *blocks_text_shared(struct blocks *blocks, const char *text, char *same, bool *failed)
{
    if (text != NULL && same != NULL && strcmp(text, same) == 0)
        return same;
    return blocks_text(blocks, text, failed);
}

void blocks_free(struct blocks *blocks)
{
    if (blocks == NULL)
        return;
    while (blocks->head != NULL) {
        struct block *next = blocks->head->next;
        free(blocks->head);
        blocks->head = next;
    }
}
