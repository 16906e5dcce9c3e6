from ._core import Result as Result
from ._core import RobustResult as RobustResult
from ._core import __version__ as __version__
from ._core import load as load
from ._core import solve as solve
from ._core import solve_robust as solve_robust
