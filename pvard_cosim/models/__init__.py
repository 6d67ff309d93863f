"""The component library, written in the equation-block language (pvard_cosim.models)."""
