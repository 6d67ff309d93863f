"""FMI 2.0 export: C code generation, modelDescription.xml, build and zip. Knows nothing of
drilling: it takes any causalised component."""

from .build import FmuSpec, build, generate_sources

__all__ = ["FmuSpec", "build", "generate_sources"]
