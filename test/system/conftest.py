"""Local fixture of the system tests: the model's compiled kernels are on disk before any node
process starts.

The model compiles its kernels with numba and caches them next to the sources; after an edit of
the model the first process to start compiles again for up to a minute. Doing it once here keeps
that cost out of every node process's start-up (and out of the tests' deadlines).
"""

import subprocess
import sys

import pytest
from harness import REPO

_WARM_UP = (
    "import numpy as np\n"
    "from omni_vehicle.model import Simulator, Vehicle, inverse_kinematics\n"
    "v = Vehicle.default()\n"
    "inverse_kinematics(v, np.zeros(3), np.zeros(v.n_pods))\n"
    "s = Simulator(v)\n"
    "s.set_setpoints(np.zeros(v.n_pods), np.ones(v.n_pods))\n"
    "s.step(10)\n"
)


@pytest.fixture(scope="session", autouse=True)
def compiled_model_cache():
    """Compile (or load) the model kernels once per session in a subprocess."""
    subprocess.run([sys.executable, "-c", _WARM_UP], cwd=REPO, timeout=600, check=True,
                   capture_output=True)
