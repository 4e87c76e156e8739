# Types for the compiled build only (tools/build_fast.py): FastCsvLog's batches formatted by C++
# (tools/fast_pxd/cxx_csv_text.pxd), the same text as sbmb.logs.csv_text.lines; csv_text's other names
# (Columns) are the Python module's.
cimport cxx_csv_text as csv_text
