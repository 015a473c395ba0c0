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
- :mod:`.digital`: the sampled controller with ETDRK4 plant substeps (digital mode).

Importing this package checks numba's on-disk cache against the kernels' sources (numba's own
check sees only each kernel's file, not the files whose kernels it calls).
"""

from __future__ import annotations

from pathlib import Path

from fuzzyrled import jit


def _guard() -> None:
    here = Path(__file__).parent
    sources = [*here.glob("*.py"), Path(jit.__file__)]
    jit.guard_cache(sources, here / "__pycache__")


_guard()
