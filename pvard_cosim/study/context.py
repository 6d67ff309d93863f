"""What every stage of the study is given."""

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Context:
    out: Path        # the study's folder; a stage writes its files there
    scheduler: object  # None (a local process pool), "local" or a Dask address
    rpm_step: int    # Figure 33's speed spacing (Figures 34-36: twice it)
    quick: bool      # a few points per stage
    progress: object  # False, or the label of the one progress display ("stage k of n: name")

    def relative(self, path):
        return Path(path).relative_to(self.out)
