/* Bridge protocol frames: CRC-16/CCITT-FALSE, encoder and resynchronising stream parser. */
#include <string.h>
#include "frame.h"

uint16_t crc16_update(uint16_t crc, uint8_t byte)
{
    uint8_t i;
    crc ^= (uint16_t)byte << 8;
    for (i = 0; i < 8; i++)
        crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    return crc;
}

void frame_parser_init(frame_parser_t *p)
{
    memset(p, 0, sizeof(*p));
}

static void drop_front(frame_parser_t *p, uint8_t k)
{
    p->n -= k;
    memmove(p->buf, p->buf + k, p->n);
}

void frame_push(frame_parser_t *p, uint8_t byte)
{
    if (p->consume) {
        drop_front(p, p->consume);
        p->consume = 0;
    }
    if (p->n == 0 && byte != FRAME_SYNC) {
        p->skipped++;
        return;
    }
    if (p->n == FRAME_MAX) { /* only when the caller skipped frame_next: keep the newest bytes */
        drop_front(p, 1);
        p->skipped++;
    }
    p->buf[p->n++] = byte;
}

uint8_t frame_next(frame_parser_t *p, frame_t *out)
{
    if (p->consume) {
        drop_front(p, p->consume);
        p->consume = 0;
    }
    for (;;) {
        uint8_t i = 0, len, total;
        uint16_t crc = 0xFFFF;
        while (i < p->n && p->buf[i] != FRAME_SYNC)
            i++;
        if (i) {
            p->skipped += i;
            drop_front(p, i);
        }
        if (p->n < 2)
            return 0;
        len = p->buf[1];
        if (len > FRAME_MAX_PAYLOAD) {
            p->bad_length++;
            drop_front(p, 1);
            continue;
        }
        total = FRAME_HEADER + len + 2;
        if (p->n < total)
            return 0;
        for (i = 1; i < total - 2; i++)
            crc = crc16_update(crc, p->buf[i]);
        if ((uint8_t)(crc >> 8) != p->buf[total - 2] || (uint8_t)crc != p->buf[total - 1]) {
            p->bad_crc++;
            drop_front(p, 1);
            continue;
        }
        out->len = len;
        out->type = p->buf[2];
        out->seq = p->buf[3];
        out->payload = p->buf + FRAME_HEADER;
        p->consume = total;
        return 1;
    }
}

uint8_t frame_encode(uint8_t *dst, uint8_t type, uint8_t seq, const uint8_t *payload, uint8_t len)
{
    uint16_t crc = 0xFFFF;
    uint8_t i;
    dst[0] = FRAME_SYNC;
    dst[1] = len;
    dst[2] = type;
    dst[3] = seq;
    memcpy(dst + FRAME_HEADER, payload, len);
    for (i = 1; i < FRAME_HEADER + len; i++)
        crc = crc16_update(crc, dst[i]);
    dst[FRAME_HEADER + len] = (uint8_t)(crc >> 8); /* high byte first: LEN..CRC is one codeword */
    dst[FRAME_HEADER + len + 1] = (uint8_t)crc;
    return FRAME_HEADER + len + 2;
}
