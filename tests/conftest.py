import os

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
# The program cache: `tests/run_all.sh` points EGJAX_CACHE at one fresh directory for the whole run,
# so test files share compiled programs (as a user's commands do); run alone, pytest uses none.
os.environ.setdefault("EGJAX_CACHE", "")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

from egjax import _programs  # noqa: E402

# every jit of the run (egjax's and the tests' own) goes to the run's persistent XLA cache, so a
# function compiled by one test file is loaded by the next (nothing when EGJAX_CACHE is "")
_programs._configure()

import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _fresh_compilation_caches():
    """Drop compiled executables between test modules (they accumulate over a long run)."""
    yield
    jax.clear_caches()
