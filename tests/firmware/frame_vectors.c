/* Host build of the firmware's frame parser (firmware/arduino/sbmb_bridge/frame.c) for the vector tests:
 * reads hex byte streams, one per line, and prints every frame found and the error counters. */
#include <stdio.h>
#include <string.h>
#include "frame.h"

int main(void)
{
    char line[65536];
    while (fgets(line, sizeof(line), stdin)) {
        frame_parser_t p;
        frame_t f;
        unsigned int b;
        const char *s = line;
        uint8_t i;
        frame_parser_init(&p);
        while (sscanf(s, "%2x", &b) == 1) {
            s += 2;
            frame_push(&p, (uint8_t)b);
            while (frame_next(&p, &f)) {
                printf("frame %u %u ", f.type, f.seq);
                for (i = 0; i < f.len; i++)
                    printf("%02x", f.payload[i]);
                printf("\n");
            }
        }
        printf("end bad_crc=%u bad_length=%u skipped=%u\n", p.bad_crc, p.bad_length, p.skipped);
        fflush(stdout);
    }
    return 0;
}
