"""SSP files: our systems written as SSP 1.0 (:mod:`.export`), and any tool's SSP 1.0 or 2.0 read
as a plan for the masters (:mod:`.reader`, its connections in :mod:`.connections`)."""

from .elements import SSPError
from .export import export_ssp
from .reader import is_ssp, plan_of, read

__all__ = ["SSPError", "export_ssp", "is_ssp", "plan_of", "read"]
