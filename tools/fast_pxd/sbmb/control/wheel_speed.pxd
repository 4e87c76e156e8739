# Augmenting declarations for the compiled build (tools/build_fast.py): WheelSpeedEstimator becomes an
# extension type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python
# object (no C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__`
# keeps every other attribute assignable, as on the class in the .py.

cdef class WheelSpeedEstimator:
    cdef dict __dict__
    cdef public object c, k_t, k_e, resistance_ohm, wheel_inertia_kg_m2, driver

