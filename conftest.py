"""Root test configuration.

BLAS threads: the suite runs on two pytest-xdist workers on a 2-core machine; a
multi-threaded BLAS inside each worker oversubscribes the cores and made small
dense solves up to 20x slower. Set before numpy is imported by any test module,
and inherited by the xdist workers.

Bending-form cache (:mod:`flexsim.beam.form_cache`): the suite writes into a temporary
folder of its own, never into the user's ``~/.cache/flexsim``. The controlling process
makes the folder and removes it at exit; xdist workers and the subprocesses tests start
inherit it through ``FLEXSIM_CACHE_DIR``. Tests of the cache itself set their own folder.
"""

import atexit
import os
import shutil
import tempfile

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

if not os.environ.get("FLEXSIM_TEST_CACHE_DIR"):  # the controller (workers inherit the variable)
    _cache = tempfile.mkdtemp(prefix="flexsim-test-cache-")
    os.environ["FLEXSIM_TEST_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, True)
os.environ["FLEXSIM_CACHE_DIR"] = os.environ["FLEXSIM_TEST_CACHE_DIR"]
