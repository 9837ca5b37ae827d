/* The C decoder as a filter, for the Python cross-check (tests/firmware/test_c_decoder.py):
 * reads a byte stream on stdin, prints one line per delivered frame
 * ("type seq boot hex-payload") and a last line of counters. argv[1]: the reset type. */
#include <stdio.h>
#include <stdlib.h>

#include "../core/frame.h"

int main(int argc, char **argv) {
    static hb_decoder_t d;
    hb_decoder_init(&d, (uint8_t)(argc > 1 ? atoi(argv[1]) : 0xFF));
    hb_frame_t f;
    int c;
    while ((c = getchar()) != EOF) {
        if (!hb_decoder_feed(&d, (uint8_t)c, &f)) continue;
        printf("%u %u %u ", f.type, f.seq, f.boot);
        for (uint8_t i = 0; i < f.len; i++) printf("%02x", f.payload[i]);
        printf("\n");
    }
    hb_link_stats_t *s = &d.stats;
    printf("stats %lu %lu %lu %lu %lu %lu %lu %lu\n", (unsigned long)s->frames, (unsigned long)s->crc_errors,
           (unsigned long)s->malformed, (unsigned long)s->oversize, (unsigned long)s->duplicates,
           (unsigned long)s->sequence_gaps, (unsigned long)s->restarts, (unsigned long)s->stale);
    return 0;
}
