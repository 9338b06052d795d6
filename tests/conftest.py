import os

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
os.environ["EGJAX_CACHE"] = ""  # no persistent compilation cache inside the test process

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _fresh_compilation_caches():
    """Drop compiled executables between test modules (they accumulate over a long run)."""
    yield
    jax.clear_caches()
