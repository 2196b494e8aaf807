"""`rgf import`: an MDF4 / CSV file of indicating data -> a bag, or published on the graph's topics."""

from .exchange_cli import add_import_arguments as add_arguments  # noqa: F401
from .exchange_cli import run_import as run  # noqa: F401
