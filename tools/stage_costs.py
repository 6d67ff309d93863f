"""Write the seconds each stage of a main-job folder took into pvard_cosim/study/costs.json, the
weights of the study's overall estimate: `python tools/stage_costs.py FOLDER full|quick`."""

import json
import sys
from pathlib import Path

COSTS = Path(__file__).resolve().parents[1] / "pvard_cosim" / "study" / "costs.json"


def main(folder, kind):
    seconds = {p.stem: round(json.loads(p.read_text())["seconds"], 1) for p in sorted(Path(folder).glob("stages/*.json"))}
    costs = json.loads(COSTS.read_text()) if COSTS.exists() else {}
    costs.setdefault("about", "Wall seconds of each stage of the main job, full and --quick, measured on 2 cores by "
                              "tools/stage_costs.py from a folder the main job wrote: the weights of its overall "
                              "estimate, scaled by how fast this machine runs the stages already done.")
    costs[kind] = seconds
    COSTS.write_text(json.dumps(costs, indent=1) + "\n")
    print(COSTS, kind, sum(seconds.values()), "s")


if __name__ == "__main__":
    main(*sys.argv[1:])
