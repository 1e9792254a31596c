"""auvpolar: the runtime over generated/ (CasADi functions, C library, proof report).

It never imports SymPy: everything symbolic was done by derivations/ and written to generated/.
"""
__version__ = "0.1.0"
