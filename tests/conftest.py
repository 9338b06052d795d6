import os

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
os.environ["EGJAX_CACHE"] = ""  # no persistent compilation cache inside the test process

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
