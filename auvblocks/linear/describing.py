"""The describing-function view of the actuator saturation.

What linear analysis cannot see
-------------------------------
At an equilibrium the actuator rates are zero and the outputs are far from
their limits, so the saturation-aware term of Eq. 30 and its first derivatives
vanish: the baseline and the proposed controller have *one* linearisation. The
saturation of Eq. 36 is itself a nonlinearity that a linearisation at an
unsaturated point does not see; :func:`saturation_describing_function` gives
the describing-function view of it.
"""

from __future__ import annotations

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from . import _args

__all__ = ["saturation_describing_function"]


def _amplitudes(amplitudes) -> NDArray[np.float64]:
    arr = _args.real_array(amplitudes, "amplitudes", "real amplitudes")
    if np.any(arr < 0):
        raise ParameterError(f"amplitudes must be >= 0, got min(amplitudes) = {np.min(arr):g}")
    return arr


def saturation_describing_function(limit: float, amplitudes: ArrayLike) -> NDArray[np.float64]:
    """Describing function N(a) of the symmetric saturation of Eq. 36.

    N(a) = 1 for a <= limit, else (2/pi) (asin(r) + r sqrt(1 - r^2)), r = limit/a,
    as ``ct.saturation_nonlinearity(limit)`` gives through ``ct.describing_function``.
    A limit cycle of the saturated loop is predicted where L(jw) = -1/N(a):
    ``ct.describing_function_response(L, ct.saturation_nonlinearity(limit), amplitudes)``.

    Parameters
    ----------
    limit : float
        Saturation limit (> 0), in the units of the saturated signal.
    amplitudes : array_like
        Amplitudes a of the sinusoid entering the saturation; finite and >= 0,
        any shape.

    Returns
    -------
    array of float
        N(a), the shape of ``amplitudes``; between 0 and 1.
    """
    lim = _args.number(limit, "limit", lo=0.0, lo_open=True)
    a = _amplitudes(amplitudes)
    return np.real(ct.describing_function(ct.saturation_nonlinearity(lim), a))
