"""SymPy derivations of any spec (a vehicle model and its control laws, derivations.spec): the
paper's own, specs/yang.py (Yang, "Point Stabilization of Full-actuated AUV in Polar Coordinates"), is one of them.

The single source of truth: everything in generated/ is written from here by `make derive`.
This package knows SymPy and nothing of the runtime in src/auvpolar/: it never imports it, and reads
only the runtime's scenario keys, as data (src/auvpolar/scenario/builtin_keys.py, by derivations.reserved).
"""
