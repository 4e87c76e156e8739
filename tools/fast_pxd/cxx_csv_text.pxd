# sbmb.logs.csv_text.lines in C++ for the compiled build (tools/build_fast.py; a module whose .pxd does
# `cimport cxx_csv_text as csv_text` is compiled as C++ and calls this for csv_text.lines, the Python
# module for every other name): the same text, written row by row into one buffer instead of a Python
# string per cell. A finite float is formatted by cxx_csv_text.h; None or a missing key is an empty
# cell; a str without a comma, quote or newline is itself; an int that fits 64 bits is its digits; any
# other value (NaN, inf, a bool, a float subclass, text that needs quotes) is what the column's format
# returns, called as Python calls it. Rows that are not all dicts are Python's.
from cpython.dict cimport PyDict_GetItem
from cpython.float cimport PyFloat_AS_DOUBLE
from cpython.object cimport PyObject
from libc.math cimport isfinite
from libc.string cimport memchr
from libcpp.string cimport string


cdef extern from "Python.h":
    bint PyFloat_CheckExact(object o)
    bint PyLong_CheckExact(object o)
    bint PyUnicode_CheckExact(object o)
    const char *PyUnicode_AsUTF8AndSize(object o, Py_ssize_t *size) except NULL
    long long PyLong_AsLongLongAndOverflow(object o, int *overflow) except? -1
    object PyUnicode_DecodeUTF8(const char *s, Py_ssize_t size, const char *errors)

cdef extern from "cxx_csv_text.h":
    int sbmb_repr_double(char *out, double v)
    int sbmb_short_double(char *out, double v)

cdef extern from "<charconv>" namespace "std" nogil:
    cdef cppclass to_chars_result:
        char *ptr
    to_chars_result to_chars(char *first, char *last, long long value)


cdef inline void _append_text(string &out, str text):
    cdef Py_ssize_t size
    cdef const char *p = PyUnicode_AsUTF8AndSize(text, &size)
    out.append(p, size)


cdef inline bint _plain(const char *p, Py_ssize_t size):
    return (memchr(p, b',', size) == NULL and memchr(p, b'"', size) == NULL
            and memchr(p, b'\n', size) == NULL)


cdef inline str lines(columns, list rows):
    cdef tuple names = columns.names
    cdef tuple exact = columns.exact
    cdef tuple formats = columns.formats
    cdef Py_ssize_t n = len(names)
    cdef Py_ssize_t i, size
    cdef PyObject *cell
    cdef char number[40]
    cdef int overflow
    cdef long long whole
    cdef double x
    cdef const char *p
    cdef string out
    for row in rows:
        if type(row) is not dict:
            from sbmb.logs import csv_text

            return csv_text.lines(columns, rows)
    out.reserve(len(rows) * n * 12)  # about a cell's length: one allocation a batch, mostly
    for row in rows:
        for i in range(n):
            if i:
                out.push_back(b',')
            cell = PyDict_GetItem(row, names[i])
            if cell == NULL:
                continue
            value = <object>cell
            if value is None:
                continue
            if PyFloat_CheckExact(value):
                x = PyFloat_AS_DOUBLE(value)
                if isfinite(x):
                    if exact[i]:
                        out.append(number, sbmb_repr_double(number, x))
                    else:
                        out.append(number, sbmb_short_double(number, x))
                    continue
            elif PyUnicode_CheckExact(value):
                p = PyUnicode_AsUTF8AndSize(value, &size)
                if _plain(p, size):
                    out.append(p, size)
                    continue
            elif PyLong_CheckExact(value):
                whole = PyLong_AsLongLongAndOverflow(value, &overflow)
                if not overflow:
                    out.append(number, to_chars(number, number + 40, whole).ptr - number)
                    continue
            _append_text(out, formats[i](value))
        out.push_back(b'\n')
    return PyUnicode_DecodeUTF8(out.data(), out.size(), NULL)
