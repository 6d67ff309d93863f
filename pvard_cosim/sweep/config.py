"""Sweep configurations in TOML (see examples/): system, optional master and step (the defaults
meet the validation targets), [base], [grid] with lists or {start, stop, num} ranges, how to
draw it (``curves``, optional ``panels``), and ``resonances = true`` to add, for each curve, the
speeds that resolve its resonance where the rpm grid is too coarse there."""

import tomllib

import numpy as np

from . import MASTER


def load(path):
    with open(path, "rb") as handle:
        config = tomllib.load(handle)
    if "system" not in config or "grid" not in config:
        raise ValueError(f"{path}: a sweep configuration needs 'system' and a [grid] table")
    grid = {}
    for name, values in config["grid"].items():
        if isinstance(values, dict):
            try:
                values = np.linspace(values["start"], values["stop"], int(values["num"])).tolist()
            except KeyError as missing:
                raise ValueError(f"{path}: grid.{name} range needs start, stop and num (missing {missing})") from None
        grid[name] = values
    return {"system": config["system"], "grid": grid, "base": config.get("base", {}),
            "master": config.get("master", MASTER), "step": config.get("step"),
            "curves": config.get("curves"), "panels": config.get("panels"),
            "resonances": bool(config.get("resonances", False))}
