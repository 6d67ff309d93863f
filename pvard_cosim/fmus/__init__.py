"""The built FMUs (*.fmu) and the systems' coupling descriptions (*.json), package data; regenerate with
`pvard-cosim build`."""
