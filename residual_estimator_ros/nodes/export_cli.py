"""`rgf export BAG --mdf4 OUT.mf4 --csv OUT.csv`: estimates, real-time RGF and averages per cycle."""

from .exchange_cli import add_export_arguments as add_arguments  # noqa: F401
from .exchange_cli import run_export as run  # noqa: F401
