/*
 * hex: the value of one hexadecimal digit, for every reader of them
 * (percent-escapes in URIs and request lines, JSON \u escapes, search
 * cursors): one definition, so that they all take the same digits.
 */
#ifndef DSOND_HEX_H
#define DSOND_HEX_H

/* 0-15 for '0'-'9', 'a'-'f' and 'A'-'F'; -1 for any other byte (EOF too). */
static inline int hex_value(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

#endif
