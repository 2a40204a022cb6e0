/*
 * blocks: memory handed out in pieces from 64 KiB blocks that never move
 * and are freed all at once. For many small texts and arrays that live as
 * long as one structure (a hierarchy walk, a compiled rig): one allocation
 * per block rather than one per text, and no header per text.
 */
#ifndef DSOND_BLOCKS_H
#define DSOND_BLOCKS_H

#include <stdbool.h>
#include <stddef.h>

struct block;

/* Start it zeroed (`= {0}`); release with blocks_free. */
struct blocks {
    struct block *head; /* the block being filled; big pieces are linked behind it */
};

/* `size` bytes that live until blocks_free, aligned for anything unless
 * `text` (then byte-aligned, packed). NULL when out of memory. */
void *blocks_alloc(struct blocks *blocks, size_t size, bool text);

/* A copy of `text` in the blocks; NULL stays NULL. Out of memory: NULL,
 * and *failed is set (so that many copies can be checked once). */
char *blocks_text(struct blocks *blocks, const char *text, bool *failed);

/* The same, except that `same` (a copy already in the blocks, may be NULL)
 * is returned when it is the same text: a file's nodes name one parent
 * file, a node's name is often its id. */
char *blocks_text_shared(struct blocks *blocks, const char *text, char *same, bool *failed);

/* Frees every block; `blocks` is empty again. Accepts NULL. */
void blocks_free(struct blocks *blocks);

#endif
