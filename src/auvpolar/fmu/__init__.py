"""FMI co-simulation FMUs (2.0 and 3.0) of the laws (auvpolar export-fmu; docs/fmu.md): export.build writes
one, variables.layout is the table of its variables. Needs a C compiler, nothing else; fmpy (the
`fmu` extra) only to load and validate them."""
from .export import VERSIONS, BuildError, FmuError, Unhonoured, build
from .variables import KINDS

__all__ = ["BuildError", "FmuError", "KINDS", "Unhonoured", "VERSIONS", "build"]
