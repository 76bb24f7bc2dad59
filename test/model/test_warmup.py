"""Cold start: whether the numba cache is warm, warming it, and a read-only install location.

The read-only test pays one cold compile of a small model kernel (the wheel loads, a few
seconds) in a subprocess: the simulator's own kernel takes minutes cold on this shared host,
and the fallback cache works per kernel the same way. Everything else here loads from the
in-tree cache.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from harness import REPO

from omni_vehicle.model import _warmup


def test_compile_notice_is_none_once_warm_up_has_run():
    _warmup.warm_up()  # loads from the in-tree cache when warm; compiles otherwise
    assert _warmup.is_cached()
    assert _warmup.compile_notice() is None


def test_the_warm_up_command_says_so_in_one_line_when_warm(capsys):
    # What ./run prints when it sets up a venv on a machine whose cache is already warm.
    _warmup.warm_up()
    assert _warmup.main([]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["omni_vehicle: the vehicle model is already compiled for this machine"]


def test_every_entry_kernel_is_warmed_up():
    # Every compiled function Python calls directly must have cache entries after warm_up(),
    # or is_cached() would stay false and every start would print the notice.
    kernels = _warmup.entry_kernels()
    names = {k.__name__ for k in kernels}
    assert {"advance", "advance_many", "_ik_one_kernel", "_fk_kernel"} <= names
    _warmup.warm_up()
    cold = [k.__name__ for k in kernels if not _warmup._has_cached_code(k)]
    assert not cold, f"kernels that warm_up() does not compile: {cold}"


def _cold_probe(env: dict) -> dict:
    code = (
        "import json, omni_vehicle.model._warmup as w\n"
        "print(json.dumps({'cached': w.is_cached(), 'notice': w.compile_notice()}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_empty_cache_reads_cold_with_the_notice(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "empty"))
    got = _cold_probe(env)  # imports only: nothing is compiled
    assert got["cached"] is False
    assert got["notice"] == ("compiling the vehicle model (first start on this machine, about "
                             f"{_warmup.COLD_COMPILE_S} s)")


def _make_read_only(root: Path) -> None:
    for dirpath, _, files in os.walk(root):
        for f in files:
            os.chmod(os.path.join(dirpath, f), 0o444)
        os.chmod(dirpath, 0o555)


def _make_writable(root: Path) -> None:
    for dirpath, _, _ in os.walk(root):
        os.chmod(dirpath, 0o755)


STEP_CODE = """
import json, omni_vehicle
import numpy as np
from omni_vehicle.model import Vehicle, _warmup, loads, wheel_loads
notice = _warmup.compile_notice()
fz = wheel_loads(Vehicle.default(), np.zeros(4))
stats = loads._loads_kernel.stats
_line = (json.dumps({"file": omni_vehicle.__file__, "notice": notice,
                  "cache_path": stats.cache_path, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values()),
                  "residual": abs(float(fz.sum()) - Vehicle.default().total_mass_kg * 9.80665)}))
"""

# Appended to both: is the package directory writable from inside the child?
WRITE_PROBE = """
import os, sys, tempfile
try:
    tempfile.TemporaryFile(dir=os.path.dirname(omni_vehicle.__file__)).close()
    ro = False
except OSError:
    ro = True
line = json.loads(_line)
line["read_only"] = ro
print(json.dumps(line))
"""

PROBE_CODE = """
import json, omni_vehicle
from omni_vehicle.model import _warmup, loads
_line = json.dumps({"advance_cached": _warmup._has_cached_code(loads._loads_kernel)})
"""


def _read_only_command(site: Path, argv: list[str]) -> list[str]:
    """``argv`` run with ``site`` read-only: by permissions, or as root (whom permissions do
    not stop) in a private mount namespace where ``site`` is a read-only bind mount."""
    if os.geteuid() != 0:
        _make_read_only(site)
        return argv
    script = ('mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" "$0" && exec "$@"')
    return ["unshare", "--mount", "sh", "-c", script, str(site), *argv]


@pytest.mark.slow
def test_a_read_only_install_compiles_into_the_user_cache_and_reuses_it(tmp_path):
    """Package in a read-only directory, NUMBA_CACHE_DIR unset: numba uses ~/.cache/numba."""
    site = tmp_path / "site"
    shutil.copytree(REPO / "omni_vehicle", site / "omni_vehicle",
                    ignore=shutil.ignore_patterns("__pycache__"))
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    env.update(HOME=str(home), PYTHONPATH=str(site))
    stepper = site / "omni_vehicle" / "model" / "loads.py"

    def run(code: str) -> dict:
        argv = _read_only_command(site, [sys.executable, "-c", code + WRITE_PROBE])
        out = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600,
                             cwd=home)
        assert out.returncode == 0, out.stderr[-3000:]
        return json.loads(out.stdout.strip().splitlines()[-1])

    try:
        first = run(STEP_CODE)  # cold: compiles the wheel-load kernel
        assert first["read_only"], "the package directory was writable in the child"
        assert first["file"] == str(site / "omni_vehicle" / "__init__.py")
        assert first["notice"] is not None and first["notice"].startswith("compiling")
        assert first["misses"] == 1 and first["hits"] == 0
        assert first["residual"] < 1e-6  # the loads carry the weight (N)
        cache_path = Path(first["cache_path"])
        assert home / ".cache" / "numba" in cache_path.parents, cache_path
        assert list(cache_path.glob("loads._loads_kernel-*.nbi")), "no index in the user cache"
        assert not list(site.rglob("__pycache__")), "numba wrote into the read-only tree"
        second = run(STEP_CODE)  # warm: loads what the first run wrote, compiles nothing
        assert second["cache_path"] == first["cache_path"]
        assert second["misses"] == 0 and second["hits"] == 1
        assert second["residual"] == first["residual"]
        # An edited source (new mtime and size) invalidates the index: cold again.
        _make_writable(site)
        os.chmod(stepper, 0o644)
        stepper.write_text(stepper.read_text() + "\n# edited\n")
        assert run(PROBE_CODE)["advance_cached"] is False
    finally:
        _make_writable(site)
