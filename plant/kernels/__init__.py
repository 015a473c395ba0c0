"""The closed loop of the RLED arm, written once, as numba kernels (:mod:`fuzzyrled.jit`).

Every run -- single, batch, sweep, each controller, the continuous and the digital mode -- is
computed by these functions over a :class:`plant.params.Row`:

- :mod:`.geometry`: link-to-obstacle distances, one dispatch on the obstacle kind;
- :mod:`.sonar`: the planner's signed distances per joint;
- :mod:`.arm`, :mod:`.motor`: the rigid arm and the armature circuits;
- :mod:`.control`: the robust two-step controller, tracking, the ``torque_only`` baseline;
- :mod:`.planner`: the fuzzy table per joint, the ``apf`` and ``attraction_only`` baselines;
- :mod:`.loop`: the closed-loop rate of one row, and what is recorded at a sample;
- :mod:`.radau`: RADAU5 (step, dense output);
- :mod:`.advance`: many steps per call, sampling the outputs (continuous mode);
- :mod:`.digital`: the sampled controller with ETDRK4 plant substeps (digital mode);
- :mod:`.batch`: loops over rows of the scalar kernels, for :mod:`plant.analysis` and results.

Importing this package checks numba's on-disk cache against the kernels' sources (numba's own
check sees only each kernel's file, not the files whose kernels it calls).
"""

from __future__ import annotations

import os
from pathlib import Path

from fuzzyrled import jit

__all__ = ["compile_note"]

_HERE = Path(__file__).parent
_SOURCES = [*_HERE.glob("*.py"), Path(jit.__file__), Path(jit.__file__).with_name("table.py")]
jit.guard_cache(_SOURCES, _HERE / "__pycache__")


def compile_note() -> str | None:
    """A line for the user when the next run will compile the kernels first, else None.

    The kernels are compiled once after an install or an update (about half a minute) and
    then loaded from numba's cache beside them; where that folder is not writable numba keeps
    its cache in the user's cache folder and this cannot tell (None).
    """
    cache = _HERE / "__pycache__"
    if not os.access(_HERE, os.W_OK) or next(cache.glob("advance.*.nbi"), None) is not None:
        return None
    return (
        "compiling the simulator's kernels first: once after an install or an update "
        "(about 30 s), then they are cached"
    )
