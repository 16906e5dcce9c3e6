from ._core import Result as Result
from ._core import RobustResult as RobustResult
from ._core import __version__ as __version__
from ._core import load as load
from ._core import solve as solve
from ._core import solve_robust as solve_robust
from ._core import IcpResult as IcpResult
from ._core import has_icp as has_icp
from ._core import icp as icp
from ._core import AlignResult as AlignResult
from ._core import align as align

from typing import Optional, Tuple, Union
import os
import numpy as np

def read_cloud(path: Union[str, os.PathLike]) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """The finite points of a PCD or PLY file, (N, 3) float64, and their normals (N, 3) or
    None. Raises ValueError with the reason when the file cannot be read."""
