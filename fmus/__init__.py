"""The built FMUs (fmus/*.fmu), shipped inside the package as pvard_cosim.fmus; regenerate with
`pvard-cosim build`."""
