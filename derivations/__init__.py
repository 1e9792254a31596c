"""SymPy derivations of Yang, "Point Stabilization of Full-actuated AUV in Polar Coordinates".

The single source of truth: everything in generated/ is written from here by `make derive`.
This package knows SymPy and nothing of the runtime in src/auvpolar/.
"""
