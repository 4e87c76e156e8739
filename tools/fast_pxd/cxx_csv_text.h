// A finite double's text as CPython writes it, for the compiled build's CSV log (cxx_csv_text.pxd):
// repr (the shortest digits that read back as the same double, the nearest of them to it) and "%.6g".
// C++17's std::to_chars gives the same digits: its shortest form is specified as the shortest that
// round-trips, the nearest of those, and its precision form as printf's, which is correctly rounded
// as Python's "%.6g" is. Only the layout is Python's own: repr writes the digits in positional
// notation when the decimal point falls within 16 digits before or 4 zeros after them, else as d.ddde+XX
// (at least two exponent digits), and adds ".0" to an integral value. Both write at most 32 characters.
#ifndef SBMB_CXX_CSV_TEXT_H
#define SBMB_CXX_CSV_TEXT_H

#include <charconv>
#include <cstring>

static inline int sbmb_repr_double(char *out, double v) {
    char sci[40];
    std::to_chars_result r = std::to_chars(sci, sci + sizeof sci, v, std::chars_format::scientific);
    const char *p = sci, *end = r.ptr;
    char *o = out;
    if (*p == '-') {
        *o++ = *p++;
    }
    char digits[20];
    int n = 0;
    for (; p < end && *p != 'e'; p++) {
        if (*p != '.') {
            digits[n++] = *p;
        }
    }
    int exp10 = 0;
    std::from_chars(p + 1 + (p[1] == '+'), end, exp10);
    int point = exp10 + 1;  // digits before the decimal point (dtoa's decpt)
    if (point <= -4 || point > 16) {
        *o++ = digits[0];
        if (n > 1) {
            *o++ = '.';
            std::memcpy(o, digits + 1, n - 1);
            o += n - 1;
        }
        *o++ = 'e';
        *o++ = exp10 < 0 ? '-' : '+';
        int e = exp10 < 0 ? -exp10 : exp10;
        if (e < 10) {
            *o++ = '0';
        }
        o = std::to_chars(o, o + 4, e).ptr;
    } else if (point <= 0) {
        *o++ = '0';
        *o++ = '.';
        std::memset(o, '0', -point);
        o += -point;
        std::memcpy(o, digits, n);
        o += n;
    } else if (point < n) {
        std::memcpy(o, digits, point);
        o += point;
        *o++ = '.';
        std::memcpy(o, digits + point, n - point);
        o += n - point;
    } else {
        std::memcpy(o, digits, n);
        o += n;
        std::memset(o, '0', point - n);
        o += point - n;
        *o++ = '.';
        *o++ = '0';
    }
    return (int)(o - out);
}

static inline int sbmb_short_double(char *out, double v) {
    return (int)(std::to_chars(out, out + 32, v, std::chars_format::general, 6).ptr - out);
}

#endif
