"""egjax: differentiable JAX solver for growth and electroelastic instabilities of soft shells."""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from importlib.metadata import PackageNotFoundError as _PNF, version as _version  # noqa: E402

from ._api import CGRSolution as CGRSolution, critical_ratios as critical_ratios  # noqa: E402
from ._base_state import (  # noqa: E402
    BaseState as BaseState,
    base_state as base_state,
    base_state_at as base_state_at,
    base_state_for_stretch as base_state_for_stretch,
    pressure_voltage as pressure_voltage,
    profile as profile,
    voltage_for_stretch as voltage_for_stretch,
)
from ._critical import (  # noqa: E402
    Critical as Critical,
    Extreme as Extreme,
    GrowthSearch as GrowthSearch,
    critical_modes as critical_modes,
    extreme as extreme,
    path_eta as path_eta,
    path_gamma as path_gamma,
)
from ._energy import omega as omega, omega_elastic as omega_elastic  # noqa: E402
from ._impedance import (  # noqa: E402
    AbstractImpedanceMethod as AbstractImpedanceMethod,
    DeterminantShooting as DeterminantShooting,
    LambdaRiccati as LambdaRiccati,
    METHOD_NAMES as METHOD_NAMES,
    InnerRiccati as InnerRiccati,
    OuterOrthonormal as OuterOrthonormal,
    OuterRiccati as OuterRiccati,
    inner_impedance as inner_impedance,
    stroh_matrix as stroh_matrix,
)
from ._modes import ModeShape as ModeShape, mode_shape as mode_shape  # noqa: E402
from ._moduli import (  # noqa: E402
    elastic_moduli as elastic_moduli,
    electroelastic_moduli as electroelastic_moduli,
    moduli_principal as moduli_principal,
)
from ._sensitivity import (  # noqa: E402
    ExtremeSensitivity as ExtremeSensitivity,
    SensitivityMap as SensitivityMap,
    extreme_sensitivity as extreme_sensitivity,
    sensitivity_map as sensitivity_map,
    critical_eta as critical_eta,
    critical_ratio as critical_ratio,
    sensitivity as sensitivity,
)
from ._sweep import (  # noqa: E402
    ConfigError as ConfigError,
    SweepConfig as SweepConfig,
    load_sweep_config as load_sweep_config,
    sweep as sweep,
)
from ._rootfind import Chandrupatla as Chandrupatla  # noqa: E402
from ._results import RESULTS as RESULTS, status_name as status_name  # noqa: E402
from ._scene import (  # noqa: E402
    AbstractConvention as AbstractConvention,
    AbstractMaterial as AbstractMaterial,
    Consistent as Consistent,
    Electric as Electric,
    Gent as Gent,
    NeoHookean as NeoHookean,
    Paper as Paper,
    Scene as Scene,
    make_scene as make_scene,
)

try:
    __version__ = _version("egjax")
except _PNF:  # pragma: no cover
    __version__ = "0.0.0"
