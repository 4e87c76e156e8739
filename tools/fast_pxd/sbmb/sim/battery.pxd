# Augmenting declarations for the compiled build (tools/build_fast.py): Battery becomes an extension type,
# its attributes slots (Python objects: what is stored is what is read back) instead of an instance dict;
# `__dict__` keeps undeclared attributes assignable.

cdef class Battery:
    cdef dict __dict__
    cdef public object cells_series, cells_parallel, capacity_ah, resistance_ohm, state_of_charge, load_w
    cdef public object charge_drawn_ah, _ocv_soc, _ocv, last_voltage_v, min_voltage_v

    cpdef open_circuit_v(self)