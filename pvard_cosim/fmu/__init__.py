"""FMI 2.0 export: C code generation, modelDescription.xml, build and zip (:mod:`.build`), and
each system's coupling description (:mod:`.coupling`). Knows nothing of drilling: it takes any
causalised component. Nothing is imported here, so that reading a constant of one module does
not load sympy."""
